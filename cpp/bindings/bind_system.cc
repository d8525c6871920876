// The SLAM system for Python: Config, System.step and the results. Conversions, validation of
// the arrays' shapes and dtypes, and docstrings only; the SLAM is in the core library.

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <opencv2/core.hpp>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <map>
#include <string>
#include <vector>

#include "bindings.h"
#include "motslam/config.h"
#include "motslam/objects/object_classes.h"
#include "motslam/system.h"
#include "motslam/io/system_archive.h"
#include "numpy_views.h"

namespace motslam::bindings {

namespace {

struct PyStepResult {
  long frame_id = -1;
  py::array_t<double> T_wc;
  std::string tracking_state;
  int num_tracked = 0;
  bool is_keyframe = false;
  std::vector<TrackedObject> objects;
  int num_object_keypoints = 0;
  int num_static_object_keypoints = 0;
  int num_object_points = 0;
  std::map<std::string, double> timings;
};

std::string dtype_of(const py::array& a) { return py::str(a.dtype()).cast<std::string>(); }

py::array as_array(py::handle obj, const char* name, const std::string& expected) {
  if (py::isinstance<py::array>(obj)) return py::reinterpret_borrow<py::array>(obj);
  py::array a = py::array::ensure(obj);  // buffer protocol (torch CPU tensors) or __array__
  if (!a) throw py::value_error(std::string(name) + ": expected " + expected);
  return a;
}

py::array_t<double> vector3(const Eigen::Vector3d& v) {
  py::array_t<double> a(3);
  auto r = a.mutable_unchecked<1>();
  for (int i = 0; i < 3; ++i) r(i) = v(i);
  return a;
}

py::array_t<double> matrix4(const SE3& T) {
  py::array_t<double> a({4, 4});
  auto r = a.mutable_unchecked<2>();
  const Eigen::Matrix4d M = T.matrix();
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) r(i, j) = M(i, j);
  return a;
}

// The binding converts the arrays into a FrameInput and refuses only what it cannot convert
// (a dtype or number of dimensions); every rule of the step contract, sizes included, is the
// engine's (check_frame_input), so a frame is checked once.

// Image (H, W) or (H, W, 3) uint8, viewed in place when C-contiguous. `keep` holds the array.
cv::Mat image_view(py::handle obj, py::array& keep) {
  const char* expected = "a uint8 array of shape (H, W) or (H, W, 3)";
  py::array a = as_array(obj, "image", expected);
  if (!a.dtype().is(py::dtype::of<std::uint8_t>())) {
    throw py::value_error(std::string("image: expected ") + expected + ", got dtype " +
                          dtype_of(a));
  }
  if (!(a.ndim() == 2 || (a.ndim() == 3 && a.shape(2) == 3))) {
    throw py::value_error(std::string("image: expected ") + expected + ", got shape " +
                          shape_text(a));
  }
  keep = py::array_t<std::uint8_t, py::array::c_style>::ensure(a);
  const int type = a.ndim() == 2 ? CV_8UC1 : CV_8UC3;
  return cv::Mat(static_cast<int>(a.shape(0)), static_cast<int>(a.shape(1)), type,
                 const_cast<void*>(keep.data()));
}

// Depth (H, W) metres, viewed in place when float32 and C-contiguous.
cv::Mat depth_view(py::handle obj, py::array& keep) {
  const char* expected = "None or a float array of shape (H, W)";
  py::array a = as_array(obj, "depth", expected);
  if (a.dtype().kind() != 'f') {
    throw py::value_error(std::string("depth: expected ") + expected + ", got dtype " +
                          dtype_of(a));
  }
  if (a.ndim() != 2) {
    throw py::value_error(std::string("depth: expected ") + expected + ", got shape " +
                          shape_text(a));
  }
  keep = py::array_t<float, py::array::c_style | py::array::forcecast>::ensure(a);
  return cv::Mat(static_cast<int>(a.shape(0)), static_cast<int>(a.shape(1)), CV_32FC1,
                 const_cast<void*>(keep.data()));
}

template <int Cols>
Eigen::Matrix<double, Eigen::Dynamic, Cols, Eigen::RowMajor> rows_or_empty(py::handle obj,
                                                                         const char* name,
                                                                         const char* expected) {
  Eigen::Matrix<double, Eigen::Dynamic, Cols, Eigen::RowMajor> out(0, Cols);
  if (obj.is_none()) return out;
  py::array_t<double> a = require_array(obj, name, {-1, Cols}, expected);
  out = rows_view<Cols>(a);
  return out;
}

Eigen::VectorXd vector_or_empty(py::handle obj, const char* name) {
  if (obj.is_none()) return Eigen::VectorXd(0);
  py::array_t<double> a = require_array(obj, name, {-1}, "(N,)");
  Eigen::VectorXd v(a.shape(0));
  auto r = a.unchecked<1>();
  for (py::ssize_t i = 0; i < a.shape(0); ++i) v(i) = r(i);
  return v;
}

// Masks: (N, H, W) bool or an (H, W) integer instance map (k + 1 = detection k).
cv::Mat instance_map(py::handle obj, int n) {
  if (obj.is_none()) return cv::Mat();
  const std::string expected =
      "a bool array (N, H, W) with N = " + std::to_string(n) + " or an integer array (H, W)";
  py::array a = as_array(obj, "detections.masks", expected);
  if (a.size() == 0) return cv::Mat();
  if (a.ndim() == 3 && a.dtype().kind() == 'b' && a.shape(0) == n) {
    const int h = static_cast<int>(a.shape(1)), w = static_cast<int>(a.shape(2));
    cv::Mat out(h, w, CV_32SC1, cv::Scalar(0));
    // The converted array must outlive its view (a temporary would be freed at the ';').
    const auto mask_array = py::array_t<bool, py::array::c_style>::ensure(a);
    const auto* planes = reinterpret_cast<const std::uint8_t*>(mask_array.data());
    const std::size_t plane = static_cast<std::size_t>(h) * static_cast<std::size_t>(w);
    std::int32_t* ids = out.ptr<std::int32_t>();  // a new Mat is continuous
    // The earlier (higher-score) detection keeps an overlapped pixel. A mask covers a small
    // part of the image, so its plane is read 8 bytes at a time and zero words are skipped.
    for (int k = n - 1; k >= 0; --k) {
      const std::uint8_t* p = planes + static_cast<std::size_t>(k) * plane;
      std::size_t i = 0;
      for (; i + 8 <= plane; i += 8) {
        std::uint64_t word;
        std::memcpy(&word, p + i, sizeof word);
        if (word == 0) continue;
        for (std::size_t j = i; j < i + 8; ++j) {
          if (p[j]) ids[j] = k + 1;
        }
      }
      for (; i < plane; ++i) {
        if (p[i]) ids[i] = k + 1;
      }
    }
    return out;
  }
  if (a.ndim() == 2 && (a.dtype().kind() == 'i' || a.dtype().kind() == 'u')) {
    const int h = static_cast<int>(a.shape(0)), w = static_cast<int>(a.shape(1));
    cv::Mat out(h, w, CV_32SC1);
    const auto ids =
        py::array_t<std::int64_t, py::array::c_style | py::array::forcecast>::ensure(a);
    auto m = ids.unchecked<2>();
    // Values beyond int32 become -1, which the engine refuses as it refuses any value < 0.
    for (int v = 0; v < h; ++v)
      for (int u = 0; u < w; ++u) {
        const std::int64_t x = m(v, u);
        out.at<std::int32_t>(v, u) =
            x > std::numeric_limits<std::int32_t>::max() ? -1 : static_cast<std::int32_t>(x);
      }
    return out;
  }
  throw py::value_error("detections.masks: expected " + expected + ", got dtype " +
                        dtype_of(a) + " and shape " + shape_text(a));
}

// The step's arguments as a FrameInput; `keep` holds the arrays its images view.
FrameInput frame_input(py::handle image, py::handle depth, double timestamp, py::handle boxes,
                       py::handle scores, py::handle labels, py::handle masks,
                       py::handle boxes3d, std::vector<py::array>& keep) {
  FrameInput in;
  keep.resize(2);
  in.image = image_view(image, keep[0]);
  if (!depth.is_none()) in.depth = depth_view(depth, keep[1]);
  in.timestamp = timestamp;
  Detections& d = in.detections;
  d.boxes = rows_or_empty<4>(boxes, "detections.boxes", "(N, 4)");
  const int n = static_cast<int>(d.boxes.rows());
  d.scores = scores.is_none() ? Eigen::VectorXd::Ones(n)
                              : vector_or_empty(scores, "detections.scores");
  if (labels.is_none()) {
    d.labels = Eigen::VectorXi::Ones(n);
  } else {
    const Eigen::VectorXd l = vector_or_empty(labels, "detections.labels");
    // Class ids are small integers; anything else (NaN, 1.7, 1e20) is refused, not truncated.
    for (Eigen::Index i = 0; i < l.size(); ++i) {
      if (!std::isfinite(l(i)) || l(i) != std::round(l(i)) || std::abs(l(i)) > 1e6) {
        throw py::value_error("detections.labels: expected integer class ids, got " +
                              std::to_string(l(i)) + " at index " + std::to_string(i));
      }
    }
    d.labels = l.cast<int>();
  }
  if (boxes3d.is_none()) {
    d.boxes3d.setConstant(n, 7, std::numeric_limits<double>::quiet_NaN());
  } else {
    d.boxes3d = rows_or_empty<7>(boxes3d, "detections.boxes3d", "(N, 7)");
  }
  d.instance_map = instance_map(masks, n);
  return in;
}

PyStepResult step(System& sys, py::handle image, py::handle depth, double timestamp,
                  py::handle boxes, py::handle scores, py::handle labels, py::handle masks,
                  py::handle boxes3d) {
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<py::array> keep;
  const FrameInput in =
      frame_input(image, depth, timestamp, boxes, scores, labels, masks, boxes3d, keep);
  const std::chrono::duration<double, std::milli> conversion =
      std::chrono::steady_clock::now() - t0;
  StepResult r;
  {
    py::gil_scoped_release release;
    r = sys.step(in);  // checks the frame first; a rejected one leaves the system unchanged
  }
  PyStepResult out;
  const StepTimings& ms = r.timings;
  out.timings = {{"conversion", conversion.count()}, {"validation", ms.validation},
                 {"extraction", ms.extraction},      {"mot", ms.mot},
                 {"map_wait", ms.map_wait},          {"tracking", ms.tracking},
                 {"objects", ms.objects},
                 {"mapping", ms.mapping},            {"total", ms.total}};
  out.frame_id = r.frame_id;
  out.T_wc = matrix4(r.T_wc);
  out.tracking_state = r.tracking_state;
  out.num_tracked = r.num_tracked;
  out.is_keyframe = r.is_keyframe;
  out.objects = r.objects;
  out.num_object_keypoints = r.num_object_keypoints;
  out.num_static_object_keypoints = r.num_static_object_keypoints;
  out.num_object_points = r.num_object_points;
  return out;
}

void check_frame(const PinholeCamera& camera, py::handle image, py::handle depth,
                 double timestamp, py::handle boxes, py::handle scores, py::handle labels,
                 py::handle masks, py::handle boxes3d) {
  std::vector<py::array> keep;
  check_frame_input(
      frame_input(image, depth, timestamp, boxes, scores, labels, masks, boxes3d, keep), camera);
}

py::tuple trajectory(const System& sys) {
  std::vector<double> t;
  std::vector<SE3> T;
  {
    py::gil_scoped_release release;
    t = sys.timestamps();
    T = sys.trajectory();
  }
  const auto n = static_cast<py::ssize_t>(T.size());
  py::array_t<double> times(n);
  py::array_t<double> poses({n, py::ssize_t{4}, py::ssize_t{4}});
  auto rt = times.mutable_unchecked<1>();
  auto rp = poses.mutable_unchecked<3>();
  for (py::ssize_t k = 0; k < n; ++k) {
    rt(k) = t[k];
    const Eigen::Matrix4d M = T[k].matrix();
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 4; ++j) rp(k, i, j) = M(i, j);
  }
  return py::make_tuple(times, poses);
}

py::array_t<double> map_points(const System& sys) {
  std::vector<Eigen::Vector3d> pts;
  {
    py::gil_scoped_release release;  // waits for a step, and for the mapping thread
    pts = sys.map_points();
  }
  auto [a, view] = new_rows<3>({static_cast<py::ssize_t>(pts.size()), 3});
  for (size_t i = 0; i < pts.size(); ++i) view.row(static_cast<Eigen::Index>(i)) = pts[i];
  return a;
}

py::list config_fields_table() {
  py::list out;
  visit_config_fields([&](const auto& f) {
    using T = typename std::decay_t<decltype(f)>::value_type;
    py::dict d;
    d["key"] = field_key(f);
    d["attribute"] = python_path(f);
    d["group"] = std::string(f.group);
    d["doc"] = std::string(f.doc);
    if constexpr (std::is_same_v<T, bool>) {
      d["type"] = "bool";
    } else {
      d["type"] = std::is_integral_v<T> ? "int" : "float";
      d["lo"] = f.range.lo;
      d["hi"] = f.range.hi;
      d["lo_open"] = f.range.lo_open;
      d["hi_open"] = f.range.hi_open;
      d["expected"] = expected_form(f.range, std::is_integral_v<T>);
    }
    out.append(d);
  });
  return out;
}

py::array_t<std::int64_t> ids_array(const std::vector<long>& ids) {
  py::array_t<std::int64_t> a(static_cast<py::ssize_t>(ids.size()));
  auto r = a.mutable_unchecked<1>();
  for (size_t i = 0; i < ids.size(); ++i) r(static_cast<py::ssize_t>(i)) = ids[i];
  return a;
}

}  // namespace

void BindSystem(py::module_& m) {
  // Save / load: a file that cannot be opened becomes the OSError of its errno
  // (FileNotFoundError, PermissionError, ...); malformed content is a ValueError.
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const ArchiveIoError& e) {
      errno = e.error_number() != 0 ? e.error_number() : EIO;
      PyErr_SetFromErrnoWithFilename(PyExc_OSError, e.path().c_str());
    }
  });
  m.def(
      "set_num_threads", [](int n) { cv::setNumThreads(n); }, py::arg("n"),
      "Threads of the engine's OpenCV and of its ORB extraction, which spreads the pyramid "
      "levels over up to n threads (cv::setNumThreads; 0 = sequential). The rest of the "
      "engine's work and Ceres run single-threaded, and results do not depend on it.");
  m.def(
      "get_num_threads", []() { return cv::getNumThreads(); },
      "Threads of the engine's OpenCV (cv::getNumThreads).");

  py::class_<Config> config(m, "Config", R"doc(
Settings of the SLAM system. Config(**kwargs) sets any of the attributes below, e.g.
Config(camera=PinholeCamera(fx, fy, cx, cy, w, h), mode="rgbd"). Defaults are ORB-SLAM3's.
check() raises ValueError naming the first setting out of its range.)doc");
  config
      .def(py::init([](py::kwargs kwargs) {
        py::object self = py::cast(Config());
        for (const auto& item : kwargs) {
          const std::string key = py::str(item.first);
          if (!py::hasattr(self, key.c_str())) {
            throw py::value_error("Config: no setting named '" + key + "'");
          }
          self.attr(key.c_str()) = item.second;
        }
        return self.cast<Config>();
      }))
      .def("check", &Config::check,
           "Raises ValueError 'Config.<name>: expected <form>, got <value>' for the first "
           "setting out of its range or breaking a rule between settings.")
      .def_readwrite("camera", &Config::camera, "PinholeCamera of the input images.")
      .def_property(
          "mode", [](const Config& c) { return mode_name(c.mode); },
          [](Config& c, const std::string& s) {
            try {
              c.mode = mode_from_name(s);
            } catch (const std::invalid_argument& e) {
              throw py::value_error(e.what());
            }
          },
          "'motslam' (default), 'rgbd' (every point from depth) or 'mono' (no depth).")
      .def_property(
          "association", [](const Config& c) { return association_name(c.association); },
          [](Config& c, const std::string& s) {
            try {
              c.association = association_from_name(s);
            } catch (const std::invalid_argument& e) {
              throw py::value_error(e.what());
            }
          },
          "motslam mode: 'sort2d' (default: SORT on the 2D boxes, the paper's) or 'world3d' "
          "(3D Kalman filter and 3D GIoU in the SLAM world frame, a low-score stage, 2D IoU "
          "for detections without a 3D box).")
      .def_property(
          "mapping", [](const Config& c) { return mapping_name(c.mapping); },
          [](Config& c, const std::string& s) {
            try {
              c.mapping = mapping_from_name(s);
            } catch (const std::invalid_argument& e) {
              throw py::value_error(e.what());
            }
          },
          "'inline' (default: a keyframe's local mapping runs inside its step, deterministic) "
          "or 'thread' (on its own thread as ORB-SLAM3's LocalMapping: a step never waits for "
          "a local BA, a newer keyframe interrupts a running one; results depend on timing).");
  // Every scalar setting from the one field table (config.h); the SORT settings are a struct
  // of their own (SortConfig, bound with the same table in bind_objects.cc).
  bool sort_bound = false;
  visit_config_fields([&](const auto& f) {
    using F = std::decay_t<decltype(f)>;
    using T = typename F::value_type;
    if constexpr (std::is_same_v<typename F::group_type, SortConfig>) {
      if (!sort_bound) {
        config.def_readwrite("sort", &Config::sort,
                             "motslam mode: SortConfig of the 2D multi-object tracker.");
        sort_bound = true;
      }
    } else {
      config.def_property(
          f.name, [f](const Config& c) { return f.of(c); }, [f](Config& c, T v) { f.of(c) = v; },
          f.doc);
    }
  });
  m.def("check_frame", &check_frame, py::arg("camera"), py::arg("image"),
        py::arg("depth") = py::none(), py::arg("timestamp") = 0.0, py::arg("boxes") = py::none(),
        py::arg("scores") = py::none(), py::arg("labels") = py::none(),
        py::arg("masks") = py::none(), py::arg("boxes3d") = py::none(), R"doc(
The checks System.step runs on a frame (its arguments, for a system of this camera), without a
system: ValueError "<field>: expected <form>, got <what>" for the first field that breaks the
step contract. The increasing-timestamp rule needs a system and is not checked here.)doc");
  m.def("object_classes", []() {
    py::dict d;
    for (const ObjectClass& c : kObjectClasses) d[py::int_(c.id)] = c.name;
    return d;
  }, "{class id: KITTI type name} of the classes a detection may carry (0 is the background).");
  m.def("config_fields", &config_fields_table, R"doc(
The field table of Config, one dict per scalar setting in settings-file order: key (as in
settings files, 'orb.n_features'), attribute (the path from a Python Config, 'n_features' or
'sort.max_age'), group ('', 'orb' or 'sort'), type ('bool', 'int' or 'float'), doc, and for
numbers the range (lo, hi, lo_open, hi_open) and the form error messages give.)doc");

  py::class_<TrackedObject>(m, "TrackedObject",
                            "A confirmed SORT track matched to a detection of the frame.")
      .def_readonly("track_id", &TrackedObject::track_id, "Stable id, >= 1.")
      .def_readonly("label", &TrackedObject::label, "Class id (motslam.labels).")
      .def_readonly("score", &TrackedObject::score,
                    "The score of the track's last matched detection.")
      .def_property_readonly(
          "box",
          [](const TrackedObject& o) {
            py::array_t<double> a(4);
            auto r = a.mutable_unchecked<1>();
            for (int i = 0; i < 4; ++i) r(i) = o.box(i);
            return a;
          },
          "(4,) float64 x1 y1 x2 y2 (px), the Kalman filter's box.")
      .def_readonly("detection_index", &TrackedObject::detection_index,
                    "Index of the matched detection in the step's input; -1 for a track "
                    "reported while missed (Config.report_missed_frames).")
      .def_readonly("has_pose", &TrackedObject::has_pose,
                    "The object has a 3D pose (Config.object_states, a 3D box seen so far).")
      .def_property_readonly(
          "T_wo", [](const TrackedObject& o) { return matrix4(o.T_wo); },
          "(4, 4) float64 object -> world (identity when has_pose is False); the object frame "
          "is the 3D box's (geometric centre, x along the length, y down).")
      .def_property_readonly(
          "dims", [](const TrackedObject& o) { return vector3(o.dims); },
          "(3,) float64 h, w, l (m): the median of its 3D detections' sizes (zeros before one).")
      .def_property_readonly(
          "velocity", [](const TrackedObject& o) { return vector3(o.velocity); },
          "(3,) float64 world-frame linear velocity (m/s).")
      .def_property_readonly(
          "pose_source", [](const TrackedObject& o) { return pose_source_name(o.pose_source); },
          "Where T_wo comes from: 'none', 'detection' (the frame's 3D box), 'points' (pose-only "
          "optimisation on its foreground points), 'predicted' (constant velocity) or "
          "'optimized' (the object local BA of this keyframe).")
      .def_readonly("num_points", &TrackedObject::num_points,
                    "Foreground points matched (inliers) in this frame.")
      .def_readonly("is_static", &TrackedObject::is_static,
                    "The object was found static (its world centre still over the last "
                    "Config.static_object_window s): its keypoints served the camera tracking "
                    "of this frame.")
      .def_readonly("confirmed", &TrackedObject::confirmed,
                    "False for a tentative track (Config.report_tentative_objects), posed from "
                    "its detection.")
      .def("__repr__", [](const TrackedObject& o) {
        return "TrackedObject(track_id=" + std::to_string(o.track_id) +
               ", label=" + std::to_string(o.label) + ", score=" + std::to_string(o.score) + ")";
      });

  py::class_<PyStepResult>(m, "StepResult", "What System.step returns for one frame.")
      .def_readonly("frame_id", &PyStepResult::frame_id)
      .def_readonly("T_wc", &PyStepResult::T_wc, "(4, 4) float64 camera -> world.")
      .def_readonly("tracking_state", &PyStepResult::tracking_state,
                    "'initializing' (no map yet), 'ok' (tracked), 'lost' (failed; the pose is "
                    "the constant-velocity prediction), 'relocalized' (tracked again after "
                    "lost frames, or by relocalisation), 'new_map' (a new map started here, "
                    "anchored at the predicted pose).")
      .def_readonly("objects", &PyStepResult::objects,
                    "motslam mode: list of TrackedObject, the confirmed tracks matched in "
                    "this frame (the tentative ones too with Config.report_tentative_objects, "
                    "the missed ones with Config.report_missed_frames; increasing track_id); "
                    "empty in other modes.")
      .def_readonly("num_object_keypoints", &PyStepResult::num_object_keypoints,
                    "Keypoints on detected objects (static ones included).")
      .def_readonly("num_static_object_keypoints", &PyStepResult::num_static_object_keypoints,
                    "Of those, keypoints on objects found static (Config.static_object_*): "
                    "used by the camera tracking and the background map.")
      .def_readonly("num_object_points", &PyStepResult::num_object_points,
                    "Foreground points in the object map at the end of the step.")
      .def_readonly("num_tracked", &PyStepResult::num_tracked, "Inlier map points.")
      .def_readonly("is_keyframe", &PyStepResult::is_keyframe)
      .def_readonly("timings", &PyStepResult::timings,
                    "Milliseconds per stage of this step (wall clock): 'conversion' (the "
                    "binding's numpy to engine copy), 'validation', 'extraction' (ORB), 'mot' "
                    "(SORT and keypoint labels), 'map_wait' (for the map lock, which the mapping "
                    "thread holds outside its solves; ~0 inline), 'tracking' (camera), "
                    "'objects', 'mapping' (local mapping and the local BA with the object BA, "
                    "keyframes only; with the mapping thread, the hand-over) and "
                    "'total' (the engine's step, conversion excluded).")
      .def("__repr__", [](const PyStepResult& r) {
        return "StepResult(frame_id=" + std::to_string(r.frame_id) + ", tracking_state='" +
               r.tracking_state + "', num_tracked=" + std::to_string(r.num_tracked) +
               ", is_keyframe=" + (r.is_keyframe ? "True" : "False") + ")";
      });

  py::class_<System>(m, "System", R"doc(
The SLAM engine (docs/design.md section 3). With Config.mapping 'inline' (default) synchronous
and deterministic: a keyframe's local mapping runs inside the step that made it. With 'thread'
it runs on its own thread; trajectory(), map_points(), save() and the other readers wait for it
to go idle, and deleting the System stops it (a running local BA is aborted).)doc")
      .def(py::init<const Config&>(), py::arg("config"))
      .def("step", &step, py::arg("image"), py::arg("depth") = py::none(),
           py::arg("timestamp") = 0.0, py::arg("boxes") = py::none(),
           py::arg("scores") = py::none(), py::arg("labels") = py::none(),
           py::arg("masks") = py::none(), py::arg("boxes3d") = py::none(),
           R"doc(
Tracks one frame. image: (H, W) or (H, W, 3) uint8; depth: (H, W) float32 metres (0, NaN,
inf = none) or None; detections: boxes (N, 4) x1y1x2y2, scores (N,) (default 1), labels (N,)
class ids (default 1, Car), masks (N, H, W) bool or an (H, W) int map (k + 1 = detection k),
boxes3d (N, 7) with NaN rows. Arrays are viewed without copies when C-contiguous of the right
dtype; the GIL is released while the engine runs. Raises ValueError naming the field for bad
input, or a timestamp not greater than the last frame's (state unchanged).)doc")
      .def("trajectory", &trajectory,
           "(timestamps (N,), T_wc (N, 4, 4)) of every frame so far, refined by the local BA.")
      .def("map_points", &map_points, "(M, 3) world positions of the map points.")
      .def("keyframe_ids", [](const System& s) { return ids_array(s.keyframe_ids()); },
           "(K,) int64 ids of the map's keyframes.")
      .def("keyframe_frame_ids", [](const System& s) { return ids_array(s.keyframe_frame_ids()); },
           "(K,) int64 frame ids the keyframes were made from.")
      .def("last_mapping_stats",
           [](const System& s) {
             const LocalMappingStats st = s.last_mapping_stats();
             py::dict d;
             d["local_keyframes"] = st.local_keyframes;
             d["fixed_keyframes"] = st.fixed_keyframes;
             d["dropped_fixed_keyframes"] = st.dropped_fixed_keyframes;
             d["local_points"] = st.local_points;
             d["ba_outliers"] = st.ba_outliers;
             d["culled_points"] = st.culled_points;
             d["triangulated_points"] = st.triangulated_points;
             d["fused_points"] = st.fused_points;
             d["culled_keyframes"] = st.culled_keyframes;
             d["bounded_keyframes"] = st.bounded_keyframes;
             d["ba_seconds"] = st.ba_seconds;
             d["object_ba_objects"] = st.object_ba_objects;
             d["object_ba_object_poses"] = st.object_ba_object_poses;
             d["object_ba_points"] = st.object_ba_points;
             d["object_ba_observations"] = st.object_ba_observations;
             d["object_ba_outliers"] = st.object_ba_outliers;
             d["aborted_bas"] = st.aborted_bas;
             d["skipped_bas"] = st.skipped_bas;
             d["discarded"] = st.discarded;
             d["seconds"] = st.seconds;
             return d;
           },
           "What the last keyframe's local mapping did (counts, BA seconds).")
      .def(
          "save",
          [](const System& s, const std::string& path) {
            py::gil_scoped_release release;
            SystemArchive::save(s, path);
          },
          py::arg("path"),
          "Writes the whole state (config, map, tracking, objects, trajectory) to `path` in "
          "the versioned motslam format (through a temporary file renamed over `path`); safe "
          "between steps from any thread. OSError when it cannot be written.")
      .def_static(
          "load",
          [](const std::string& path) {
            py::gil_scoped_release release;
            return SystemArchive::load(path);
          },
          py::arg("path"),
          "A new System from a file written by save(): it continues exactly as the saved one "
          "would have. ValueError naming the file and the fault (not a motslam map file, a "
          "format version this build does not read, truncated, checksum mismatch); OSError "
          "(FileNotFoundError, ...) when it cannot be read.")
      .def(
          "last_timestamp",
          [](const System& s) { return s.last_timestamp(); },
          "Timestamp of the last frame stepped, or None before the first.")
      .def_property_readonly("config", &System::config)
      .def("mapping_thread_stats",
           [](const System& s) {
             const MappingThreadStats st = s.mapping_thread_stats();
             py::dict d;
             d["keyframes"] = st.keyframes;
             d["aborted_bas"] = st.aborted_bas;
             d["skipped_bas"] = st.skipped_bas;
             d["discarded"] = st.discarded;
             d["max_queued"] = st.max_queued;
             d["seconds"] = st.seconds;
             return d;
           },
           "Config.mapping 'thread': totals of the mapping thread so far: keyframes processed, "
           "local BAs stopped by a newer keyframe (aborted_bas), keyframes whose fusion, BA and "
           "culling were skipped as newer ones waited (skipped_bas), keyframes dropped by a new "
           "map (discarded), the most keyframes queued at once, and the wall time (s) of each "
           "keyframe's local mapping. All zero inline.")
      .def_property_readonly("num_map_points", [](const System& s) {
        py::gil_scoped_release release;  // waits for the mapping thread to go idle
        return s.num_map_points();
      })
      .def_property_readonly("num_keyframes", [](const System& s) {
        py::gil_scoped_release release;
        return s.num_keyframes();
      });
}

}  // namespace motslam::bindings
