// SO3, SE3 and Sim3 for Python: conversions and docstrings only.

#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <sstream>

#include "bindings.h"
#include "motslam/geometry/se3.h"
#include "motslam/geometry/sim3.h"
#include "motslam/geometry/so3.h"
#include "numpy_views.h"

namespace motslam::bindings {

namespace {

template <class G>
constexpr const char* tangent_shape() {
  if constexpr (G::kDoF == 3) return "(3,)";
  if constexpr (G::kDoF == 6) return "(6,)";
  return "(7,)";
}

template <class G>
constexpr const char* matrix_shape() {
  return G::kDim == 3 ? "(3, 3)" : "(4, 4)";
}

// Applies g to every row of an (N, 3) array without the GIL.
template <class G>
py::array_t<double> act_rows(const G& g, py::handle points) {
  py::array_t<double> in = require_array(points, "points", {-1, 3}, "(N, 3)");
  const ConstRowsView<3> P = rows_view<3>(in);
  auto [out, Q] = new_rows<3>({P.rows(), 3});
  {
    py::gil_scoped_release release;
    for (Eigen::Index i = 0; i < P.rows(); ++i) Q.row(i) = (g * P.row(i).transpose()).transpose();
  }
  return out;
}

// The pickled state is the 1-tuple (matrix,); anything else is a ValueError naming that form.
template <class G>
G from_state(const py::object& state, const std::string& name) {
  const std::string form = std::string("a 1-tuple (T,) with T a ") + matrix_shape<G>() +
                           " float array of a valid " + name;
  if (!py::isinstance<py::tuple>(state) || py::len(state) != 1) {
    throw py::value_error(name + ".__setstate__: state must be " + form + ", got " +
                          py::repr(state).cast<std::string>());
  }
  const std::string arg = name + ".__setstate__: state[0]";
  const auto T = require_fixed<typename G::MatrixType>(state.cast<py::tuple>()[0], arg.c_str(),
                                                       matrix_shape<G>());
  return G::from_matrix(T);
}

template <class G>
void bind_common(py::class_<G>& c, const char* name, const char* tangent_doc) {
  c.def(py::init<>(), "The identity.")
      .def_static(
          "exp",
          [](py::handle xi) {
            return G::exp(require_fixed<typename G::Tangent>(xi, "xi", tangent_shape<G>()));
          },
          py::arg("xi"), (std::string("Exponential map of a tangent vector ") + tangent_doc)
                             .c_str())
      .def_static(
          "from_matrix",
          [](py::handle T, double tol) {
            return G::from_matrix(
                require_fixed<typename G::MatrixType>(T, "T", matrix_shape<G>()), tol);
          },
          py::arg("T"), py::arg("tol") = 1e-5,
          "From its matrix; raises ValueError when the rotation block is not a rotation within "
          "tol (max |R^T R - I| and |det R - 1|). The default admits matrices printed with 6 "
          "significant digits, as in KITTI files.")
      .def_static("interpolate", &G::interpolate, py::arg("a"), py::arg("b"), py::arg("s"),
                  "Geodesic interpolation a * exp(s * log(a^-1 * b)): a at s=0, b at s=1.")
      .def("log", &G::log, (std::string("Logarithm, the tangent ") + tangent_doc).c_str())
      .def("inverse", &G::inverse, "The inverse transform.")
      .def(
          "__mul__", [](const G& a, const G& b) { return a * b; }, py::is_operator(),
          "Composition: (a * b).act(p) == a.act(b.act(p)).")
      .def("act", &act_rows<G>, py::arg("points"),
           "Transforms points (N, 3) -> (N, 3). float64 input is read in place.")
      .def("matrix", &G::matrix, "The matrix representation.")
      .def("adjoint", &G::adjoint,
           "Adjoint matrix Ad: g * exp(x) * g^-1 == exp(Ad @ x).")
      .def("__copy__", [](const G& g) { return G(g); })
      .def("__deepcopy__", [](const G& g, py::dict) { return G(g); }, py::arg("memo"))
      .def(py::pickle([](const G& g) { return py::make_tuple(g.matrix()); },
                      [name = std::string(name)](const py::object& state) {
                        return from_state<G>(state, name);
                      }))
      .def("__repr__", [name = std::string(name)](const G& g) {
        std::ostringstream os;
        os << name << "(log="
           << g.log().transpose().format(Eigen::IOFormat(6, Eigen::DontAlignCols, ", ", ", ", "",
                                                         "", "[", "]"))
           << ")";
        return os.str();
      });
}

}  // namespace

void BindGeometry(py::module_& m) {
  py::class_<SO3> so3(m, "SO3", "Rotation in 3D, stored as a unit quaternion.");
  bind_common(so3, "SO3", "omega (3,): axis * angle in radians.");
  so3.def("quaternion",
          [](const SO3& R) { return Eigen::Vector4d(R.quaternion().coeffs()); },
          "Unit quaternion [qx, qy, qz, qw] (scalar last, as scipy's Rotation.as_quat).");

  py::class_<SE3> se3(m, "SE3",
                      "Rigid transform p -> R p + t. Name instances by the frames they map: "
                      "T_wc maps camera points to the world.");
  bind_common(se3, "SE3", "xi (6,) = [v (translation part), omega (rotation part)].");
  se3.def(py::init([](py::handle R, py::handle t) {
            return SE3(require_fixed<Eigen::Matrix3d>(R, "R", "(3, 3)"),
                       require_fixed<Eigen::Vector3d>(t, "t", "(3,)"));
          }),
          py::arg("R"), py::arg("t"),
          "From a rotation matrix R (3, 3) and translation t (3,); raises ValueError when R is "
          "not a rotation.")
      .def("rotation", &SE3::rotation, "R (3, 3).")
      .def("translation", &SE3::translation, "t (3,).")
      .def("so3", &SE3::so3, "The rotation as an SO3.");

  py::class_<Sim3> sim3(m, "Sim3", "Similarity transform p -> s R p + t (s > 0).");
  bind_common(sim3, "Sim3",
              "xi (7,) = [v (translation part), omega (rotation part), sigma = log s].");
  sim3.def(py::init([](py::handle R, py::handle t, double scale) {
             return Sim3(require_fixed<Eigen::Matrix3d>(R, "R", "(3, 3)"),
                         require_fixed<Eigen::Vector3d>(t, "t", "(3,)"), scale);
           }),
           py::arg("R"), py::arg("t"), py::arg("scale") = 1.0,
           "From a rotation R (3, 3), translation t (3,) and scale > 0; raises ValueError "
           "otherwise.")
      .def("rotation", &Sim3::rotation, "R (3, 3), without the scale.")
      .def("translation", &Sim3::translation, "t (3,).")
      .def("scale", &Sim3::scale, "s > 0.")
      .def("so3", &Sim3::so3, "The rotation as an SO3.");
}

}  // namespace motslam::bindings
