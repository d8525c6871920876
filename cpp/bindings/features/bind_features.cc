// ORB extraction and descriptor matching for Python: conversions and docstrings only.

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <opencv2/core.hpp>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "bindings.h"
#include "motslam/features/orb_extractor.h"
#include "motslam/features/orb_matcher.h"
#include "numpy_views.h"

namespace motslam::bindings {

namespace {

using U8Array = py::array_t<std::uint8_t, py::array::c_style>;

// What OrbExtractor.extract returns to Python: arrays, one row per keypoint.
struct PyOrbFeatures {
  py::array_t<double> keypoints;     // (N, 2) level-0 pixels
  py::array_t<std::int32_t> octaves;  // (N,)
  py::array_t<float> angles;         // (N,) degrees
  py::array_t<float> responses;      // (N,)
  py::array_t<float> sizes;          // (N,) level-0 pixels
  py::array_t<std::uint8_t> descriptors;  // (N, 32)
};

std::string dtype_text(const py::array& a) { return py::str(a.dtype()).cast<std::string>(); }

// A C-contiguous uint8 (or bool, same bytes) array from `obj`, checked to be (H, W) or, with
// allow_colour, (H, W, 3). Throws ValueError naming `name`.
U8Array require_image(py::handle obj, const char* name, bool allow_colour, bool allow_bool) {
  const std::string expected =
      allow_colour ? "a uint8 array of shape (H, W) or (H, W, 3)"
                   : (allow_bool ? "a uint8 or bool array of shape (H, W)"
                                 : "a uint8 array of shape (H, W)");
  if (!py::isinstance<py::array>(obj)) {
    const std::string type = py::str(py::type::of(obj).attr("__name__"));
    throw py::value_error(std::string(name) + ": expected " + expected +
                          ", got an object of type " + type);
  }
  py::array a = py::reinterpret_borrow<py::array>(obj);
  const bool is_u8 = a.dtype().is(py::dtype::of<std::uint8_t>());
  const bool is_bool = allow_bool && a.dtype().is(py::dtype::of<bool>());
  if (!is_u8 && !is_bool) {
    throw py::value_error(std::string(name) + ": expected " + expected + ", got dtype " +
                          dtype_text(a));
  }
  const bool shape_ok = (a.ndim() == 2 || (allow_colour && a.ndim() == 3 && a.shape(2) == 3)) &&
                        a.shape(0) > 0 && a.shape(1) > 0;
  if (!shape_ok) {
    throw py::value_error(std::string(name) + ": expected " + expected + ", got shape " +
                          shape_text(a));
  }
  if (is_bool) a = a.attr("view")(py::dtype::of<std::uint8_t>());
  return U8Array::ensure(a);
}

// Descriptors (N, 32) uint8, C-contiguous.
U8Array require_descriptors(py::handle obj, const char* name) {
  const char* expected = "a uint8 array of shape (N, 32)";
  if (!py::isinstance<py::array>(obj)) {
    throw py::value_error(std::string(name) + ": expected " + expected);
  }
  py::array a = py::reinterpret_borrow<py::array>(obj);
  if (!a.dtype().is(py::dtype::of<std::uint8_t>())) {
    throw py::value_error(std::string(name) + ": expected " + expected + ", got dtype " +
                          dtype_text(a));
  }
  if (a.ndim() != 2 || a.shape(1) != kOrbDescriptorBytes) {
    throw py::value_error(std::string(name) + ": expected " + expected + ", got shape " +
                          shape_text(a));
  }
  return U8Array::ensure(a);
}

cv::Mat mat_view(const U8Array& a) {
  const int channels = a.ndim() == 3 ? static_cast<int>(a.shape(2)) : 1;
  return cv::Mat(static_cast<int>(a.shape(0)), static_cast<int>(a.shape(1)),
                 CV_MAKETYPE(CV_8U, channels), const_cast<std::uint8_t*>(a.data()));
}

PyOrbFeatures extract(const OrbExtractor& orb, py::handle image, py::handle mask) {
  const U8Array img = require_image(image, "image", true, false);
  U8Array msk;
  if (!mask.is_none()) {
    msk = require_image(mask, "mask", false, true);
    if (msk.shape(0) != img.shape(0) || msk.shape(1) != img.shape(1)) {
      throw py::value_error("mask: expected shape (" + std::to_string(img.shape(0)) + ", " +
                            std::to_string(img.shape(1)) + ") like the image, got " +
                            shape_text(msk));
    }
  }
  OrbFeatures f;
  {
    const cv::Mat img_m = mat_view(img);
    const cv::Mat msk_m = mask.is_none() ? cv::Mat() : mat_view(msk);
    py::gil_scoped_release release;
    f = orb.extract(img_m, msk_m);
  }
  const py::ssize_t n = static_cast<py::ssize_t>(f.keypoints.size());
  PyOrbFeatures out{py::array_t<double>({n, py::ssize_t{2}}), py::array_t<std::int32_t>(n),
                    py::array_t<float>(n),  py::array_t<float>(n),
                    py::array_t<float>(n),  py::array_t<std::uint8_t>({n, py::ssize_t{32}})};
  double* kp = out.keypoints.mutable_data();
  std::int32_t* oct = out.octaves.mutable_data();
  float* ang = out.angles.mutable_data();
  float* rsp = out.responses.mutable_data();
  float* sz = out.sizes.mutable_data();
  std::uint8_t* desc = out.descriptors.mutable_data();
  for (py::ssize_t i = 0; i < n; ++i) {
    const cv::KeyPoint& k = f.keypoints[i];
    kp[2 * i] = k.pt.x;
    kp[2 * i + 1] = k.pt.y;
    oct[i] = k.octave;
    ang[i] = k.angle;
    rsp[i] = k.response;
    sz[i] = k.size;
    std::memcpy(desc + 32 * i, f.descriptors.ptr<std::uint8_t>(static_cast<int>(i)), 32);
  }
  return out;
}

py::array_t<std::int32_t> hamming(py::handle a, py::handle b) {
  const U8Array A = require_descriptors(a, "a"), B = require_descriptors(b, "b");
  py::array_t<std::int32_t> out({A.shape(0), B.shape(0)});
  if (A.shape(0) == 0 || B.shape(0) == 0) return out;
  const cv::Mat Am = mat_view(A), Bm = mat_view(B);
  cv::Mat O(static_cast<int>(A.shape(0)), static_cast<int>(B.shape(0)), CV_32SC1,
            out.mutable_data());
  {
    py::gil_scoped_release release;
    hamming_distances(Am, Bm, O);  // writes into `out`: same size and type
  }
  return out;
}

py::array_t<std::int32_t> brute_force(py::handle d1, py::handle d2, py::handle angles1,
                                      py::handle angles2, int max_distance, double ratio) {
  const U8Array A = require_descriptors(d1, "descriptors1");
  const U8Array B = require_descriptors(d2, "descriptors2");
  BruteForceParams p;
  p.max_distance = max_distance;
  p.ratio = ratio;
  p.check_orientation = !angles1.is_none() || !angles2.is_none();
  std::vector<cv::KeyPoint> k1, k2;
  if (p.check_orientation) {
    if (angles1.is_none() || angles2.is_none()) {
      throw py::value_error("angles1, angles2: give both (degrees) or neither");
    }
    const py::array_t<double> a1 =
        require_array(angles1, "angles1", {A.shape(0)}, "(N1,) with N1 = len(descriptors1)");
    const py::array_t<double> a2 =
        require_array(angles2, "angles2", {B.shape(0)}, "(N2,) with N2 = len(descriptors2)");
    const auto r1 = a1.unchecked<1>();
    const auto r2 = a2.unchecked<1>();
    for (py::ssize_t i = 0; i < A.shape(0); ++i) {
      if (!std::isfinite(static_cast<float>(r1(i)))) {
        throw py::value_error("angles1: expected finite values (degrees)");
      }
    }
    for (py::ssize_t i = 0; i < B.shape(0); ++i) {
      if (!std::isfinite(static_cast<float>(r2(i)))) {
        throw py::value_error("angles2: expected finite values (degrees)");
      }
    }
    for (py::ssize_t i = 0; i < A.shape(0); ++i) {
      k1.emplace_back(0.f, 0.f, 31.f, static_cast<float>(r1(i)));
    }
    for (py::ssize_t i = 0; i < B.shape(0); ++i) {
      k2.emplace_back(0.f, 0.f, 31.f, static_cast<float>(r2(i)));
    }
  }
  std::vector<DescriptorMatch> m;
  {
    const cv::Mat Am = A.shape(0) > 0 ? mat_view(A) : cv::Mat();
    const cv::Mat Bm = B.shape(0) > 0 ? mat_view(B) : cv::Mat();
    py::gil_scoped_release release;
    m = match_brute_force(Am, k1, Bm, k2, p);
  }
  py::array_t<std::int32_t> out({static_cast<py::ssize_t>(m.size()), py::ssize_t{3}});
  std::int32_t* o = out.mutable_data();
  for (size_t i = 0; i < m.size(); ++i) {
    o[3 * i] = m[i].query;
    o[3 * i + 1] = m[i].train;
    o[3 * i + 2] = m[i].distance;
  }
  return out;
}

template <class T>
py::array_t<T> to_array(const std::vector<T>& v) {
  py::array_t<T> a(static_cast<py::ssize_t>(v.size()));
  std::copy(v.begin(), v.end(), a.mutable_data());
  return a;
}

}  // namespace

void BindFeatures(py::module_& m) {
  py::class_<PyOrbFeatures>(m, "OrbFeatures",
                            "ORB keypoints and descriptors of one image, one row per keypoint.")
      .def_readonly("keypoints", &PyOrbFeatures::keypoints,
                    "(N, 2) float64: pixel (u, v) in level-0 (full-image) coordinates.")
      .def_readonly("octaves", &PyOrbFeatures::octaves, "(N,) int32: pyramid level.")
      .def_readonly("angles", &PyOrbFeatures::angles,
                    "(N,) float32: orientation in degrees in [0, 360), from +u towards +v.")
      .def_readonly("responses", &PyOrbFeatures::responses, "(N,) float32: FAST score.")
      .def_readonly("sizes", &PyOrbFeatures::sizes,
                    "(N,) float32: patch diameter in level-0 pixels (31 * 1.2**octave).")
      .def_readonly("descriptors", &PyOrbFeatures::descriptors,
                    "(N, 32) uint8: 256-bit rBRIEF descriptors.")
      .def("__len__", [](const PyOrbFeatures& f) { return f.octaves.shape(0); });

  py::class_<OrbExtractor>(m, "OrbExtractor",
                           "ORB-SLAM-style ORB extractor: scale pyramid, FAST per cell with a "
                           "fallback threshold, quadtree spread per level, intensity-centroid "
                           "orientation, rBRIEF descriptors. Deterministic.")
      .def(py::init([](int n_features, double scale_factor, int n_levels, int ini_fast,
                       int min_fast) {
             OrbConfig c;
             c.n_features = n_features;
             c.scale_factor = scale_factor;
             c.n_levels = n_levels;
             c.ini_fast = ini_fast;
             c.min_fast = min_fast;
             return OrbExtractor(c);  // std::invalid_argument -> ValueError
           }),
           py::arg("n_features") = 2000, py::arg("scale_factor") = 1.2, py::arg("n_levels") = 8,
           py::arg("ini_fast") = 20, py::arg("min_fast") = 7,
           "ValueError unless n_features >= 1, scale_factor > 1, n_levels >= 1 and "
           "1 <= min_fast <= ini_fast <= 255.")
      .def("extract", &extract, py::arg("image"), py::arg("mask") = py::none(),
           "Features of a uint8 image (H, W) grey or (H, W, 3) RGB, without the GIL. mask: "
           "optional (H, W) uint8/bool; keypoints on mask 0 are dropped before the spread, "
           "so the budget goes elsewhere.")
      .def_property_readonly("n_features",
                             [](const OrbExtractor& o) { return o.config().n_features; })
      .def_property_readonly("scale_factor",
                             [](const OrbExtractor& o) { return o.config().scale_factor; })
      .def_property_readonly("n_levels", [](const OrbExtractor& o) { return o.config().n_levels; })
      .def_property_readonly("ini_fast", [](const OrbExtractor& o) { return o.config().ini_fast; })
      .def_property_readonly("min_fast", [](const OrbExtractor& o) { return o.config().min_fast; })
      .def_property_readonly(
          "scale_factors", [](const OrbExtractor& o) { return to_array(o.scale_factors()); },
          "(L,) float64: scale_factor**level.")
      .def_property_readonly(
          "level_sigma2", [](const OrbExtractor& o) { return to_array(o.level_sigma2()); },
          "(L,) float64: scale_factors**2, the position variance per level in px^2.")
      .def_property_readonly(
          "features_per_level",
          [](const OrbExtractor& o) {
            std::vector<std::int32_t> v(o.features_per_level().begin(),
                                        o.features_per_level().end());
            return to_array(v);
          },
          "(L,) int32: keypoint budget per level (geometric, summing to n_features).");

  m.attr("ORB_TH_LOW") = kOrbThLow;
  m.attr("ORB_TH_HIGH") = kOrbThHigh;
  m.def("hamming_distance", &hamming, py::arg("a"), py::arg("b"),
        "(N, M) int32 Hamming distances between the rows of a (N, 32) uint8 and b (M, 32) "
        "uint8.");
  m.def("match_descriptors", &brute_force, py::arg("descriptors1"), py::arg("descriptors2"),
        py::arg("angles1") = py::none(), py::arg("angles2") = py::none(),
        py::arg("max_distance") = kOrbThLow, py::arg("ratio") = 0.8,
        "Brute-force matching of descriptors1 (N1, 32) against descriptors2 (N2, 32): nearest "
        "neighbour with distance <= max_distance and best < ratio * second best, each row of "
        "descriptors2 used once; with angles1/angles2 (degrees) also ORB-SLAM's rotation-"
        "consistency check (30 bins). Returns (K, 3) int32 rows [index1, index2, distance].");
}

}  // namespace motslam::bindings
