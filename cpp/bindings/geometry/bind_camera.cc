// PinholeCamera and the KITTI box functions for Python: conversions and docstrings only.

#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "bindings.h"
#include "motslam/geometry/box3d.h"
#include "motslam/geometry/camera.h"
#include "numpy_views.h"

namespace motslam::bindings {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

py::array_t<double> project(const PinholeCamera& cam, py::handle points_c) {
  py::array_t<double> in = require_array(points_c, "points_c", {-1, 3}, "(N, 3)");
  const ConstRowsView<3> P = rows_view<3>(in);
  auto [out, UV] = new_rows<2>({P.rows(), 2});
  {
    py::gil_scoped_release release;
    for (Eigen::Index i = 0; i < P.rows(); ++i) {
      const Eigen::Vector3d p = P.row(i).transpose();
      // Behind the camera the pinhole formula gives a mirrored pixel; NaN says "not seen".
      UV.row(i) = p.z() > 0.0 ? cam.project(p).transpose() : Eigen::RowVector2d(kNaN, kNaN);
    }
  }
  return out;
}

py::array_t<double> project_jacobian(const PinholeCamera& cam, py::handle points_c) {
  py::array_t<double> in = require_array(points_c, "points_c", {-1, 3}, "(N, 3)");
  const ConstRowsView<3> P = rows_view<3>(in);
  auto [out, J] = new_rows<6>({P.rows(), 2, 3});
  for (Eigen::Index i = 0; i < P.rows(); ++i) {
    const Eigen::Matrix<double, 2, 3, Eigen::RowMajor> Ji =
        cam.project_jacobian(P.row(i).transpose());
    J.row(i) = Eigen::Map<const Eigen::Matrix<double, 1, 6>>(Ji.data());
  }
  return out;
}

py::array_t<double> unproject(const PinholeCamera& cam, py::handle uv, py::handle depth) {
  py::array_t<double> uv_a = require_array(uv, "uv", {-1, 2}, "(N, 2)");
  py::array_t<double> d_a =
      require_array(depth, "depth", {uv_a.shape(0)}, "(N,) with N = len(uv)");
  const ConstRowsView<2> UV = rows_view<2>(uv_a);
  const auto d = d_a.unchecked<1>();
  auto [out, P] = new_rows<3>({UV.rows(), 3});
  for (Eigen::Index i = 0; i < UV.rows(); ++i) {
    P.row(i) = cam.unproject(UV.row(i).transpose(), d(i)).transpose();
  }
  return out;
}

py::array_t<bool> in_image(const PinholeCamera& cam, py::handle uv, double border) {
  py::array_t<double> uv_a = require_array(uv, "uv", {-1, 2}, "(N, 2)");
  const ConstRowsView<2> UV = rows_view<2>(uv_a);
  py::array_t<bool> out(UV.rows());
  bool* o = out.mutable_data();
  for (Eigen::Index i = 0; i < UV.rows(); ++i) o[i] = cam.in_image(UV.row(i).transpose(), border);
  return out;
}

Box3d box_row(const ConstRowsView<7>& B, Eigen::Index i) {
  return Box3d::from_vector(B.row(i).transpose());
}

py::array_t<double> box3d_corners(py::handle boxes) {
  py::array_t<double> in = require_array(boxes, "boxes", {-1, 7}, "(N, 7)");
  const ConstRowsView<7> B = rows_view<7>(in);
  auto [out, C] = new_rows<24>({B.rows(), 8, 3});
  for (Eigen::Index i = 0; i < B.rows(); ++i) {
    const Eigen::Matrix<double, 8, 3, Eigen::RowMajor> Ci = box_row(B, i).corners();
    C.row(i) = Eigen::Map<const Eigen::Matrix<double, 1, 24>>(Ci.data());
  }
  return out;
}

py::tuple box3d_to_pose(py::handle boxes) {
  py::array_t<double> in = require_array(boxes, "boxes", {-1, 7}, "(N, 7)");
  const ConstRowsView<7> B = rows_view<7>(in);
  auto [poses, T] = new_rows<16>({B.rows(), 4, 4});
  auto [dims, D] = new_rows<3>({B.rows(), 3});
  for (Eigen::Index i = 0; i < B.rows(); ++i) {
    if (!B.row(i).allFinite()) {  // a "no 3D box" row stays a NaN row
      T.row(i).setConstant(kNaN);
      D.row(i).setConstant(kNaN);
      continue;
    }
    const Box3d b = box_row(B, i);
    const Eigen::Matrix<double, 4, 4, Eigen::RowMajor> Ti = b.pose().matrix();
    T.row(i) = Eigen::Map<const Eigen::Matrix<double, 1, 16>>(Ti.data());
    D.row(i) = b.dims().transpose();
  }
  return py::make_tuple(poses, dims);
}

py::array_t<double> pose_to_box3d(py::handle T_co, py::handle dims) {
  py::array_t<double> T_a = require_array(T_co, "T_co", {-1, 4, 4}, "(N, 4, 4)");
  py::array_t<double> D_a =
      require_array(dims, "dims", {T_a.shape(0), 3}, "(N, 3) [h, w, l] with N = len(T_co)");
  const auto T = T_a.unchecked<3>();
  const ConstRowsView<3> D = rows_view<3>(D_a);
  auto [out, B] = new_rows<7>({T_a.shape(0), 7});
  for (py::ssize_t i = 0; i < T_a.shape(0); ++i) {
    Eigen::Matrix4d Ti;
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) Ti(r, c) = T(i, r, c);
    if (!Ti.allFinite() || !D.row(i).allFinite()) {
      B.row(i).setConstant(kNaN);
      continue;
    }
    SE3 pose;
    try {
      pose = SE3::from_matrix(Ti);
    } catch (const std::invalid_argument& e) {
      throw py::value_error("T_co[" + std::to_string(i) + "]: " + e.what());
    }
    B.row(i) = Box3d::from_pose(pose, D.row(i).transpose()).to_vector().transpose();
  }
  return out;
}

py::array_t<double> project_box3d(py::handle boxes, const PinholeCamera& cam, double near_z) {
  if (!(near_z > 0.0)) throw py::value_error("near_z: expected a distance > 0");
  py::array_t<double> in = require_array(boxes, "boxes", {-1, 7}, "(N, 7)");
  const ConstRowsView<7> B = rows_view<7>(in);
  auto [out, R] = new_rows<4>({B.rows(), 4});
  {
    py::gil_scoped_release release;
    for (Eigen::Index i = 0; i < B.rows(); ++i) {
      R.row(i) = box_row(B, i).project_to_image(cam, near_z).transpose();
    }
  }
  return out;
}

}  // namespace

void BindCamera(py::module_& m) {
  py::class_<PinholeCamera>(m, "PinholeCamera",
                            "Pinhole camera without distortion. Pixels: u right, v down, the "
                            "centre of the top-left pixel at (0, 0); camera frame x right, y "
                            "down, z forward.")
      .def(py::init<double, double, double, double, int, int>(), py::arg("fx"), py::arg("fy"),
           py::arg("cx"), py::arg("cy"), py::arg("width"), py::arg("height"),
           "Raises ValueError unless fx, fy > 0 and width, height > 0.")
      .def_static(
          "from_K",
          [](py::handle K, int width, int height) {
            const Eigen::Matrix3d k = require_fixed<Eigen::Matrix3d>(K, "K", "(3, 3)");
            return PinholeCamera(k(0, 0), k(1, 1), k(0, 2), k(1, 2), width, height);
          },
          py::arg("K"), py::arg("width"), py::arg("height"),
          "From an intrinsic matrix (its skew is ignored).")
      .def("K", &PinholeCamera::K, "Intrinsic matrix (3, 3).")
      .def("project", &project, py::arg("points_c"),
           "Pixels (N, 2) of camera-frame points (N, 3); NaN rows for points with z <= 0.")
      .def("project_jacobian", &project_jacobian, py::arg("points_c"),
           "d(u, v)/d(x, y, z) for each point: (N, 2, 3).")
      .def("unproject", &unproject, py::arg("uv"), py::arg("depth"),
           "Camera-frame points (N, 3) of pixels uv (N, 2) at depth (N,) (their z).")
      .def("in_image", &in_image, py::arg("uv"), py::arg("border") = 0.0,
           "(N,) bool: border <= u < width - border and border <= v < height - border.")
      .def_property_readonly("fx", &PinholeCamera::fx)
      .def_property_readonly("fy", &PinholeCamera::fy)
      .def_property_readonly("cx", &PinholeCamera::cx)
      .def_property_readonly("cy", &PinholeCamera::cy)
      .def_property_readonly("width", &PinholeCamera::width)
      .def_property_readonly("height", &PinholeCamera::height)
      .def(py::pickle(
          [](const PinholeCamera& c) {
            return py::make_tuple(c.fx(), c.fy(), c.cx(), c.cy(), c.width(), c.height());
          },
          [](const py::tuple& s) {
            return PinholeCamera(s[0].cast<double>(), s[1].cast<double>(), s[2].cast<double>(),
                                 s[3].cast<double>(), s[4].cast<int>(), s[5].cast<int>());
          }))
      .def("__repr__", [](const PinholeCamera& c) {
        return "PinholeCamera(fx=" + std::to_string(c.fx()) + ", fy=" + std::to_string(c.fy()) +
               ", cx=" + std::to_string(c.cx()) + ", cy=" + std::to_string(c.cy()) +
               ", width=" + std::to_string(c.width()) + ", height=" +
               std::to_string(c.height()) + ")";
      });

  m.def("box3d_corners", &box3d_corners, py::arg("boxes"),
        "Corners (N, 8, 3) in the camera frame of KITTI boxes (N, 7) [x, y, z, h, w, l, ry] "
        "(location = bottom centre). Devkit order: in the box frame x = l/2 "
        "[1,1,-1,-1,1,1,-1,-1], y = [0,0,0,0,-h,-h,-h,-h], z = w/2 [1,-1,-1,1,1,-1,-1,1].");
  m.def("box3d_to_pose", &box3d_to_pose, py::arg("boxes"),
        "(T_co (N, 4, 4), dims (N, 3) [h, w, l]) of KITTI boxes (N, 7): the object frame has "
        "its origin at the geometric centre, location + (0, -h/2, 0), and axes R_y(ry). "
        "Non-finite rows give NaN rows.");
  m.def("pose_to_box3d", &pose_to_box3d, py::arg("T_co"), py::arg("dims"),
        "KITTI boxes (N, 7) from object poses T_co (N, 4, 4) and dims (N, 3) [h, w, l]; ry is "
        "the heading of the object's x axis in the camera's x-z plane, wrapped to (-pi, pi]. "
        "Raises ValueError naming the row when a rotation is not a rotation.");
  m.def("project_box3d", &project_box3d, py::arg("boxes"), py::arg("camera"),
        py::arg("near_z") = 0.1,
        "2D boxes (N, 4) [x1, y1, x2, y2] of the images of KITTI boxes (N, 7): the solid is "
        "clipped at z = near_z, its vertices projected, their bounds clipped to [0, width] x "
        "[0, height]. NaN rows when nothing is visible.");
}

}  // namespace motslam::bindings
