// Multi-object tracking for Python: linear assignment, the SORT tracker and keypoint labels.
// Conversions, validation of the arrays' shapes and dtypes, and docstrings only.

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <opencv2/core.hpp>

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "bindings.h"
#include "motslam/config.h"
#include "motslam/objects/hungarian.h"
#include "motslam/objects/keypoint_labels.h"
#include "motslam/objects/box3d_kalman_filter.h"
#include "motslam/objects/giou3d.h"
#include "motslam/objects/sort_tracker.h"
#include "motslam/objects/world3d_tracker.h"
#include "numpy_views.h"

namespace motslam::bindings {

namespace {

using Points = Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor>;
using Boxes = SortTracker::Boxes;

std::string dtype_text(const py::array& a) { return py::str(a.dtype()).cast<std::string>(); }

// An integer array of `shape` (-1 = any) as int64; empty arrays of any numeric dtype pass.
py::array_t<std::int64_t> require_int_array(py::handle obj, const char* name,
                                            const std::vector<py::ssize_t>& shape,
                                            const char* expected) {
  auto fail = [&](const std::string& got) {
    throw py::value_error(std::string(name) + ": expected an integer array of shape " +
                          expected + ", got " + got);
  };
  py::array a = py::array::ensure(obj);
  if (!a) fail("an object that is not an array");
  if (a.ndim() != static_cast<py::ssize_t>(shape.size())) fail("shape " + shape_text(a));
  for (size_t i = 0; i < shape.size(); ++i) {
    if (shape[i] >= 0 && a.shape(i) != shape[i]) fail("shape " + shape_text(a));
  }
  const char kind = a.dtype().kind();
  if (kind != 'i' && kind != 'u' && a.size() > 0) fail("dtype " + dtype_text(a));
  return py::array_t<std::int64_t, py::array::c_style | py::array::forcecast>::ensure(a);
}

template <int Cols>
Eigen::Matrix<double, Eigen::Dynamic, Cols, Eigen::RowMajor> float_rows(py::handle obj,
                                                                         const char* name,
                                                                         const char* expected) {
  py::array_t<double> a = require_array(obj, name, {-1, Cols}, expected);
  return rows_view<Cols>(a);
}

std::vector<int> int_vector(const py::array_t<std::int64_t>& a, const char* name) {
  std::vector<int> out(static_cast<size_t>(a.size()));
  const std::int64_t* p = a.data();
  for (size_t i = 0; i < out.size(); ++i) {
    if (p[i] < std::numeric_limits<int>::min() || p[i] > std::numeric_limits<int>::max()) {
      throw py::value_error(std::string(name) + ": entry " + std::to_string(i) +
                            " does not fit a 32-bit integer");
    }
    out[i] = static_cast<int>(p[i]);
  }
  return out;
}

py::array_t<std::int32_t> to_array(const std::vector<int>& v) {
  py::array_t<std::int32_t> a(static_cast<py::ssize_t>(v.size()));
  std::copy(v.begin(), v.end(), a.mutable_data());
  return a;
}

py::tuple py_linear_assignment(py::handle cost) {
  py::array_t<double> a = require_array(cost, "cost", {-1, -1}, "(N, M)");
  const auto r = a.unchecked<2>();
  Eigen::MatrixXd c(a.shape(0), a.shape(1));
  for (py::ssize_t i = 0; i < a.shape(0); ++i)
    for (py::ssize_t j = 0; j < a.shape(1); ++j) c(i, j) = r(i, j);
  Assignment result;
  {
    py::gil_scoped_release release;
    result = linear_assignment(c);
  }
  py::array_t<std::int64_t> rows(result.size()), cols(result.size());
  std::copy(result.rows.begin(), result.rows.end(), rows.mutable_data());
  std::copy(result.cols.begin(), result.cols.end(), cols.mutable_data());
  return py::make_tuple(rows, cols);
}

std::vector<Track> py_update(SortTracker& tracker, py::handle boxes, py::handle scores,
                             py::handle labels) {
  // An empty frame may come as an empty list or array of any shape.
  const py::array any = py::array::ensure(boxes);
  const bool empty = any && any.size() == 0 && any.ndim() == 1;
  const Boxes b = empty ? Boxes(0, 4) : float_rows<4>(boxes, "boxes", "(N, 4) [x1, y1, x2, y2]");
  py::array_t<double> s_a = require_array(scores, "scores", {b.rows()}, "(N,) with N = len(boxes)");
  const py::array_t<std::int64_t> l_a =
      require_int_array(labels, "labels", {b.rows()}, "(N,) with N = len(boxes)");
  Eigen::VectorXd s(b.rows());
  const auto sr = s_a.unchecked<1>();
  for (Eigen::Index i = 0; i < b.rows(); ++i) s(i) = sr(i);
  const std::vector<int> l = int_vector(l_a, "labels");
  const Eigen::VectorXi lv = Eigen::Map<const Eigen::VectorXi>(l.data(), b.rows());
  py::gil_scoped_release release;
  return tracker.update(b, s, lv);
}

using Vector7 = Eigen::Matrix<double, 7, 1>;

Vector7 vector7(py::handle obj, const char* name, const char* expected) {
  py::array_t<double> a = require_array(obj, name, {7}, expected);
  const auto r = a.unchecked<1>();
  Vector7 v;
  for (int k = 0; k < 7; ++k) v(k) = r(k);
  return v;
}

py::array_t<double> vector_array(const Eigen::VectorXd& v) {
  py::array_t<double> a(static_cast<py::ssize_t>(v.size()));
  std::copy(v.data(), v.data() + v.size(), a.mutable_data());
  return a;
}

py::array_t<double> matrix_array(const Eigen::MatrixXd& m) {
  py::array_t<double> a({static_cast<py::ssize_t>(m.rows()), static_cast<py::ssize_t>(m.cols())});
  auto w = a.mutable_unchecked<2>();
  for (Eigen::Index i = 0; i < m.rows(); ++i)
    for (Eigen::Index j = 0; j < m.cols(); ++j) w(i, j) = m(i, j);
  return a;
}

OrientedBox oriented_box(py::handle obj, const char* name) {
  const Vector7 v = vector7(obj, name, "(7,) [x, y, z, yaw, l, w, h]");
  if (!v.allFinite() || !(v(4) > 0.0 && v(5) > 0.0 && v(6) > 0.0)) {
    throw py::value_error(std::string(name) +
                          ": expected finite [x, y, z, yaw, l, w, h] with l, w, h > 0");
  }
  return OrientedBox::from_vector(v);
}

std::vector<Track> py_update_world3d(World3dTracker& tracker, py::handle boxes, py::handle scores,
                                     py::handle labels, py::handle boxes3d, const SE3& T_wc) {
  const py::array any = py::array::ensure(boxes);
  const bool empty = any && any.size() == 0 && any.ndim() == 1;
  World3dDetections d;
  d.boxes = empty ? Boxes(0, 4) : float_rows<4>(boxes, "boxes", "(N, 4) [x1, y1, x2, y2]");
  const Eigen::Index n = d.boxes.rows();
  py::array_t<double> s_a = require_array(scores, "scores", {n}, "(N,) with N = len(boxes)");
  const py::array_t<std::int64_t> l_a =
      require_int_array(labels, "labels", {n}, "(N,) with N = len(boxes)");
  d.scores.resize(n);
  const auto sr = s_a.unchecked<1>();
  for (Eigen::Index i = 0; i < n; ++i) d.scores(i) = sr(i);
  const std::vector<int> l = int_vector(l_a, "labels");
  d.labels = Eigen::Map<const Eigen::VectorXi>(l.data(), n);
  if (n == 0) {
    d.boxes3d.resize(0, 7);
  } else {
    d.boxes3d = float_rows<7>(boxes3d, "boxes3d", "(N, 7) [x, y, z, h, w, l, ry] or NaN rows");
    if (d.boxes3d.rows() != n) {
      throw py::value_error("boxes3d: expected (N, 7) with N = len(boxes), got " +
                            std::to_string(d.boxes3d.rows()) + " rows");
    }
  }
  py::gil_scoped_release release;
  return tracker.update(d, T_wc);
}

Points keypoint_rows(py::handle keypoints) {
  Points uv = float_rows<2>(keypoints, "keypoints", "(N, 2) [u, v]");
  if (!uv.allFinite()) throw py::value_error("keypoints: expected finite pixel coordinates");
  return uv;
}

// The instance map as a CV_32SC1 Mat: a C-contiguous int32 array is viewed in place (`keep`
// holds it), other integer arrays are converted (values must fit int32).
cv::Mat instance_map_of(py::handle obj, py::array& keep) {
  const char* expected = "(H, W) (k + 1 = detection k, 0 none)";
  py::array a = py::array::ensure(obj);
  if (a && a.ndim() == 2 && a.dtype().is(py::dtype::of<std::int32_t>()) &&
      (a.flags() & py::array::c_style)) {
    keep = a;
    return cv::Mat(static_cast<int>(a.shape(0)), static_cast<int>(a.shape(1)), CV_32SC1,
                   const_cast<void*>(a.data()));
  }
  const py::array_t<std::int64_t> b = require_int_array(obj, "instance_map", {-1, -1}, expected);
  cv::Mat m(static_cast<int>(b.shape(0)), static_cast<int>(b.shape(1)), CV_32SC1);
  const std::int64_t* p = b.data();
  int* q = m.ptr<int>();
  for (py::ssize_t i = 0; i < b.size(); ++i) {
    if (p[i] < 0 || p[i] > std::numeric_limits<int>::max()) {
      throw py::value_error("instance_map: expected values >= 0 (k + 1 = detection k), got " +
                            std::to_string(p[i]));
    }
    q[i] = static_cast<int>(p[i]);
  }
  return m;
}

py::array_t<std::int32_t> py_label_keypoints(py::handle keypoints, py::handle instance_map,
                                             py::handle detection_track_ids, int margin_px) {
  const Points uv = keypoint_rows(keypoints);
  py::array keep;
  const cv::Mat map = instance_map_of(instance_map, keep);
  const std::vector<int> ids = int_vector(
      require_int_array(detection_track_ids, "detection_track_ids", {-1}, "(K,)"),
      "detection_track_ids");
  std::vector<int> labels;
  {
    py::gil_scoped_release release;
    labels = label_keypoints(uv, map, ids, margin_px);
  }
  return to_array(labels);
}

py::array_t<std::int32_t> py_label_keypoints_in_boxes(py::handle keypoints, py::handle boxes,
                                                      py::handle detection_track_ids,
                                                      double margin_px) {
  const Points uv = keypoint_rows(keypoints);
  const Boxes b = float_rows<4>(boxes, "boxes", "(K, 4) [x1, y1, x2, y2]");
  const std::vector<int> ids = int_vector(
      require_int_array(detection_track_ids, "detection_track_ids", {b.rows()},
                        "(K,) with K = len(boxes)"),
      "detection_track_ids");
  return to_array(label_keypoints_in_boxes(uv, b, ids, margin_px));
}

py::array_t<double> box_array(const Eigen::Vector4d& b) {
  py::array_t<double> a(4);
  std::copy(b.data(), b.data() + 4, a.mutable_data());
  return a;
}

}  // namespace

void BindMot(py::module_& m) {
  m.def("linear_assignment", &py_linear_assignment, py::arg("cost"),
        R"doc(Minimum-cost assignment of the rows of cost (N, M) to its columns (Hungarian
algorithm). Returns (rows, cols), int64 arrays of the pairs in increasing row order. +inf
marks a forbidden pair: the result has the most pairs avoiding them, then the least cost (a
finite matrix gives min(N, M) pairs, scipy.optimize.linear_sum_assignment's optimum). Raises
ValueError for NaN or -inf entries or a non-2D cost.)doc");

  const SortConfig d;
  py::class_<SortConfig> sort_config(m, "SortConfig",
                                     "Settings of SortTracker (see sort_tracker.h).");
  sort_config.def(py::init([](double iou_threshold, int max_age, int min_hits,
                              bool class_aware, bool persistent_confirmation) {
                    SortConfig c;
                    c.iou_threshold = iou_threshold;
                    c.max_age = max_age;
                    c.min_hits = min_hits;
                    c.class_aware = class_aware;
                    c.persistent_confirmation = persistent_confirmation;
                    c.validate();
                    return c;
                  }),
                  py::arg("iou_threshold") = d.iou_threshold, py::arg("max_age") = d.max_age,
                  py::arg("min_hits") = d.min_hits, py::arg("class_aware") = d.class_aware,
                  py::arg("persistent_confirmation") = d.persistent_confirmation,
                  "Raises ValueError naming the field unless 0 <= iou_threshold <= 1, "
                  "max_age >= 0 and min_hits >= 0.");
  // The attributes and their docs come from Config's field table (config.h).
  visit_config_fields([&](const auto& f) {
    using F = std::decay_t<decltype(f)>;
    if constexpr (std::is_same_v<typename F::group_type, SortConfig>) {
      sort_config.def_readwrite(f.name, f.member, f.doc);
    }
  });
  sort_config
      .def("__repr__", [](const SortConfig& c) {
        return "SortConfig(iou_threshold=" + std::to_string(c.iou_threshold) +
               ", max_age=" + std::to_string(c.max_age) + ", min_hits=" +
               std::to_string(c.min_hits) + ", class_aware=" + (c.class_aware ? "True" : "False") +
               ", persistent_confirmation=" + (c.persistent_confirmation ? "True" : "False") + ")";
      });

  py::class_<Track>(m, "Track", "One live track of SortTracker (read-only).")
      .def_readonly("track_id", &Track::track_id, "Stable id >= 1.")
      .def_readonly("label", &Track::label, "Class id of the detection that created it.")
      .def_readonly("score", &Track::score, "Score of its last matched detection.")
      .def_property_readonly(
          "box", [](const Track& t) { return box_array(t.box); },
          "(4,) x1 y1 x2 y2: the filter's box (fused, new, or predicted when unmatched).")
      .def_readonly("confirmed", &Track::confirmed)
      .def_readonly("detection_index", &Track::detection_index,
                    "This frame's detection it was matched to or created from; -1 when none.")
      .def_readonly("hits", &Track::hits, "Matched detections, the creating one not counted.")
      .def_readonly("hit_streak", &Track::hit_streak, "Matched detections in a row.")
      .def_readonly("age", &Track::age, "Frames since creation.")
      .def_readonly("time_since_update", &Track::time_since_update,
                    "Frames since its last detection (0 = this frame).")
      .def("__repr__", [](const Track& t) {
        return "Track(track_id=" + std::to_string(t.track_id) + ", label=" +
               std::to_string(t.label) + ", confirmed=" + (t.confirmed ? "True" : "False") +
               ", detection_index=" + std::to_string(t.detection_index) +
               ", time_since_update=" + std::to_string(t.time_since_update) + ")";
      });

  py::class_<SortTracker>(m, "SortTracker", R"doc(
SORT multi-object tracker of 2D boxes: a Kalman filter per track on [u, v, s, r, du, dv, ds],
Hungarian assignment on 1 - IoU with an IoU gate, tracks erased after more than max_age frames
unseen, confirmed after min_hits matches in a row. Follows abewley's sort.py; see
cpp/include/motslam/objects/sort_tracker.h for the exact rules.)doc")
      .def(py::init<const SortConfig&, double>(), py::arg("config") = SortConfig(),
           py::arg("high_score") = 0.0,
           "high_score: detections scoring under it only extend tracks the first stage left "
           "unmatched (ByteTrack's second stage) and never start one; 0: off (sort.py).")
      .def("update", &py_update, py::arg("boxes"), py::arg("scores"), py::arg("labels"),
           "Tracks one frame: boxes (N, 4) x1 y1 x2 y2 (x2 > x1, y2 > y1, finite), scores "
           "(N,), labels (N,) integer class ids. Returns all live tracks in id order. Raises "
           "ValueError naming the argument for bad input (the tracker is then unchanged).")
      .def("tracks", &SortTracker::tracks, "The live tracks after the last update.")
      .def("reset", &SortTracker::reset, "No tracks, frame_count 0, ids restart at 1.")
      .def_property_readonly("config", &SortTracker::config)
      .def_property_readonly("high_score", &SortTracker::high_score)
      .def_property_readonly("frame_count", &SortTracker::frame_count);

  m.def(
      "giou_3d",
      [](py::handle a, py::handle b) { return giou_3d(oriented_box(a, "a"), oriented_box(b, "b")); },
      py::arg("a"), py::arg("b"),
      "3D GIoU of two boxes (7,) [x, y, z, yaw, l, w, h] (geometric centre, yaw about the "
      "vertical y axis as rot_y, length along the box's x, width along its z, height along y), "
      "as AB3DMOT computes it: bird's-eye intersection times height overlap over the union, "
      "minus the share of the enclosing volume (convex hull of the corners) outside the union.");
  m.def(
      "iou_3d",
      [](py::handle a, py::handle b) { return iou_3d(oriented_box(a, "a"), oriented_box(b, "b")); },
      py::arg("a"), py::arg("b"), "3D IoU of two boxes (7,) as giou_3d takes them.");
  m.def(
      "world_box",
      [](py::handle box_c, const SE3& T_wc) {
        return vector_array(world_box(vector7(box_c, "box_c", "(7,) [x, y, z, h, w, l, ry]"), T_wc));
      },
      py::arg("box_c"), py::arg("T_wc"),
      "A camera-frame KITTI box (7,) [x, y, z, h, w, l, ry] as the world box (7,) [x, y, z, "
      "yaw, l, w, h] (geometric centre) under the camera -> world pose T_wc.");

  py::class_<Box3dKalmanFilter>(m, "Box3dKalmanFilter", R"doc(
AB3DMOT's constant-velocity Kalman filter on [x, y, z, yaw, l, w, h, vx, vy, vz] (see
cpp/include/motslam/objects/box3d_kalman_filter.h for the matrices and the yaw correction).)doc")
      .def(py::init([](py::handle z) {
             return Box3dKalmanFilter(vector7(z, "z", "(7,) [x, y, z, yaw, l, w, h]"));
           }),
           py::arg("z"), "A filter born at the measurement z (7,), zero velocity.")
      .def("predict", &Box3dKalmanFilter::predict)
      .def(
          "update",
          [](Box3dKalmanFilter& f, py::handle z) {
            f.update(vector7(z, "z", "(7,) [x, y, z, yaw, l, w, h]"));
          },
          py::arg("z"))
      .def_property_readonly("x", [](const Box3dKalmanFilter& f) { return vector_array(f.state()); },
                             "(10,) the state.")
      .def_property_readonly(
          "P", [](const Box3dKalmanFilter& f) { return matrix_array(f.covariance()); },
          "(10, 10) the covariance.")
      .def_static("F", []() { return matrix_array(Box3dKalmanFilter::F()); })
      .def_static("Q", []() { return matrix_array(Box3dKalmanFilter::Q()); })
      .def_static("P0", []() { return matrix_array(Box3dKalmanFilter::P0()); })
      .def_static("R", []() { return matrix_array(Box3dKalmanFilter::R()); })
      .def_static("corrected_yaw", &Box3dKalmanFilter::corrected_yaw, py::arg("predicted"),
                  py::arg("measured"));

  const World3dOptions wo;
  py::class_<World3dOptions>(m, "World3dOptions",
                             "Settings of World3dTracker (world3d_tracker.h; Config.world3d_*).")
      .def(py::init([](double giou_threshold, double iou_threshold, double high_score,
                       double low_score, double max_distance, int max_age, int min_hits) {
             World3dOptions o;
             o.giou_threshold = giou_threshold;
             o.iou_threshold = iou_threshold;
             o.high_score = high_score;
             o.low_score = low_score;
             o.max_distance = max_distance;
             o.max_age = max_age;
             o.min_hits = min_hits;
             try {
               o.validate();
             } catch (const std::invalid_argument& e) {
               throw py::value_error(e.what());
             }
             return o;
           }),
           py::arg("giou_threshold") = wo.giou_threshold, py::arg("iou_threshold") = wo.iou_threshold,
           py::arg("high_score") = wo.high_score, py::arg("low_score") = wo.low_score,
           py::arg("max_distance") = wo.max_distance, py::arg("max_age") = wo.max_age,
           py::arg("min_hits") = wo.min_hits)
      .def_readonly("giou_threshold", &World3dOptions::giou_threshold)
      .def_readonly("iou_threshold", &World3dOptions::iou_threshold)
      .def_readonly("high_score", &World3dOptions::high_score)
      .def_readonly("low_score", &World3dOptions::low_score)
      .def_readonly("max_distance", &World3dOptions::max_distance)
      .def_readonly("max_age", &World3dOptions::max_age)
      .def_readonly("min_hits", &World3dOptions::min_hits)
      .def("__repr__", [](const World3dOptions& o) {
        return "World3dOptions(giou_threshold=" + number_text(o.giou_threshold) +
               ", iou_threshold=" + number_text(o.iou_threshold) +
               ", high_score=" + number_text(o.high_score) +
               ", low_score=" + number_text(o.low_score) +
               ", max_distance=" + number_text(o.max_distance) +
               ", max_age=" + std::to_string(o.max_age) +
               ", min_hits=" + std::to_string(o.min_hits) + ")";
      });

  py::class_<World3dTracker>(m, "World3dTracker", R"doc(
World-frame 3D multi-object tracker (Config.association "world3d"): AB3DMOT's 3D Kalman filter
and 3D GIoU with Hungarian assignment, a low-score second stage, 2D IoU for detections without a
3D box. Returns SortTracker's Track rows; see cpp/include/motslam/objects/world3d_tracker.h.)doc")
      .def(py::init<const World3dOptions&>(), py::arg("options") = World3dOptions())
      .def("update", &py_update_world3d, py::arg("boxes"), py::arg("scores"), py::arg("labels"),
           py::arg("boxes3d"), py::arg("T_wc"),
           "Associates one frame: boxes (N, 4), scores (N,), labels (N,), boxes3d (N, 7) "
           "camera-frame [x, y, z, h, w, l, ry] (NaN rows: none) under the camera -> world pose "
           "T_wc. Returns all live tracks in id order.")
      .def(
          "fuse", [](World3dTracker& t, const SE3& T_wc) { t.fuse(T_wc); }, py::arg("T_wc"),
           "Fuses the last update's 3D boxes with the frame's final camera -> world pose.")
      .def("forget_world", &World3dTracker::forget_world)
      .def("tracks", &World3dTracker::tracks)
      .def(
          "world_box_of",
          [](const World3dTracker& t, int id) -> py::object {
            const auto b = t.world_box_of(id);
            if (!b) return py::none();
            return vector_array(*b);
          },
          py::arg("track_id"), "The track's 3D state [x, y, z, yaw, l, w, h], or None.")
      .def("reset", &World3dTracker::reset)
      .def_property_readonly("frame_count", &World3dTracker::frame_count);

  m.def(
      "detection_track_ids",
      [](const std::vector<Track>& tracks, int num_detections) {
        return to_array(detection_track_ids(tracks, num_detections));
      },
      py::arg("tracks"), py::arg("num_detections"),
      "(K,) int32: per detection the id of the confirmed track matched to or created from it, "
      "-1 when none.");

  m.def("label_keypoints", &py_label_keypoints, py::arg("keypoints"), py::arg("instance_map"),
        py::arg("detection_track_ids"), py::arg("margin_px") = 0,
        R"doc(Object label per keypoint (N,) int32: 0 background, the track id on a confirmed
object, -1 on a detected object without a confirmed track. keypoints (N, 2) [u, v] (on pixel
(round(u), round(v))); instance_map (H, W) integers, k + 1 on detection k, 0 none;
detection_track_ids (K,) a track id > 0 or -1 per detection; masks dilated by a disc of
radius margin_px (a keypoint off every mask takes the nearest one within the margin).)doc");
  m.def("label_keypoints_in_boxes", &py_label_keypoints_in_boxes, py::arg("keypoints"),
        py::arg("boxes"), py::arg("detection_track_ids"), py::arg("margin_px") = 0.0,
        "As label_keypoints with boxes (K, 4) x1 y1 x2 y2 grown by margin_px for masks; a "
        "keypoint inside several boxes takes the smallest.");
}

}  // namespace motslam::bindings
