// Pose-only optimisation for Python: conversions and docstrings only.

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <string>
#include <vector>

#include "bindings.h"
#include "motslam/features/orb_extractor.h"
#include "motslam/optimization/cost_functions.h"
#include "motslam/optimization/pose_optimizer.h"
#include "numpy_views.h"

namespace motslam::bindings {

namespace {

struct PyPoseResult {
  SE3 T_cw;
  py::array_t<bool> inliers;
  int num_inliers, passes_run, iterations;
  bool success;
};

PyPoseResult optimize_pose(const PinholeCamera& camera, const SE3& T_cw_init, py::handle uv,
                           py::handle points_w, py::handle inv_sigma2, int passes,
                           int iterations_per_pass, double chi2_threshold, double huber_delta,
                           int robust_passes, bool reset_each_pass, int min_inliers,
                           bool use_ceres) {
  py::array_t<double> uv_a = require_array(uv, "uv", {-1, 2}, "(N, 2)");
  py::array_t<double> p_a =
      require_array(points_w, "points_w", {uv_a.shape(0), 3}, "(N, 3) with N = len(uv)");
  const ConstRowsView<2> UV = rows_view<2>(uv_a);
  const ConstRowsView<3> P = rows_view<3>(p_a);
  std::vector<PoseCorrespondence> corr(static_cast<size_t>(UV.rows()));
  for (Eigen::Index i = 0; i < UV.rows(); ++i) {
    corr[i].uv = UV.row(i).transpose();
    corr[i].p_w = P.row(i).transpose();
  }
  if (!inv_sigma2.is_none()) {
    py::array_t<double> w_a =
        require_array(inv_sigma2, "inv_sigma2", {uv_a.shape(0)}, "(N,) with N = len(uv)");
    const auto w = w_a.unchecked<1>();
    for (Eigen::Index i = 0; i < UV.rows(); ++i) corr[i].inv_sigma2 = w(i);
  }
  PoseOptimizerOptions o;
  o.passes = passes;
  o.iterations_per_pass = iterations_per_pass;
  o.chi2_threshold = chi2_threshold;
  o.huber_delta = huber_delta;
  o.robust_passes = robust_passes;
  o.reset_each_pass = reset_each_pass;
  o.min_inliers = min_inliers;
  o.use_ceres = use_ceres;
  const PoseOptimizer opt(camera, o);  // std::invalid_argument -> ValueError
  PoseOptimizationResult r;
  {
    py::gil_scoped_release release;
    r = opt.optimize(T_cw_init, corr);
  }
  py::array_t<bool> flags(static_cast<py::ssize_t>(corr.size()));
  auto f = flags.mutable_unchecked<1>();
  for (size_t i = 0; i < corr.size(); ++i) f(static_cast<py::ssize_t>(i)) = r.inlier[i];
  return {r.T_cw, flags, r.num_inliers, r.passes_run, r.iterations, r.success};
}

}  // namespace

void BindOptimization(py::module_& m) {
  py::class_<PyPoseResult>(m, "PoseOptimizationResult",
                           "Result of optimize_pose: the world -> camera pose and the inliers.")
      .def_readonly("T_cw", &PyPoseResult::T_cw, "Optimised world -> camera pose (SE3).")
      .def_readonly("inliers", &PyPoseResult::inliers,
                    "(N,) bool: chi2 <= chi2_threshold after the last pass.")
      .def_readonly("num_inliers", &PyPoseResult::num_inliers)
      .def_readonly("passes_run", &PyPoseResult::passes_run)
      .def_readonly("iterations", &PyPoseResult::iterations,
                    "Levenberg-Marquardt iterations over all passes.")
      .def_readonly("success", &PyPoseResult::success,
                    "False when too few correspondences lay in front of the camera (then T_cw "
                    "is the initial pose and no correspondence an inlier) or a solve failed.")
      .def("__repr__", [](const PyPoseResult& r) {
        return "PoseOptimizationResult(num_inliers=" + std::to_string(r.num_inliers) +
               ", passes_run=" + std::to_string(r.passes_run) +
               ", success=" + (r.success ? "True" : "False") + ")";
      });

  const PoseOptimizerOptions d;
  m.def("optimize_pose", &optimize_pose, py::arg("camera"), py::arg("T_cw_init"), py::arg("uv"),
        py::arg("points_w"), py::arg("inv_sigma2") = py::none(), py::kw_only(),
        py::arg("passes") = d.passes, py::arg("iterations_per_pass") = d.iterations_per_pass,
        py::arg("chi2_threshold") = d.chi2_threshold, py::arg("huber_delta") = d.huber_delta,
        py::arg("robust_passes") = d.robust_passes, py::arg("reset_each_pass") = d.reset_each_pass,
        py::arg("min_inliers") = d.min_inliers, py::arg("use_ceres") = d.use_ceres,
        "ORB-SLAM's pose-only optimisation: T_cw (world -> camera) from pixels uv (N, 2) "
        "of world points points_w (N, 3), weights inv_sigma2 (N,) = 1/sigma^2 of each keypoint's "
        "pyramid level (default 1). Huber loss (delta sqrt(5.991)) in the first robust_passes "
        "passes; after each pass correspondences with chi2 > chi2_threshold are outliers for "
        "the next (re-tested every pass). Each pass is a dense 6-dof Levenberg-Marquardt, or "
        "Ceres' with use_ceres=True (the same step rules and minimum, slower). Runs without the "
        "GIL.");
  m.def("octave_inv_sigma2", &octave_inv_sigma2, py::arg("octave"),
        py::arg("scale_factor") = 1.2,
        "1 / sigma^2 of a keypoint of pyramid level `octave`, sigma = scale_factor^octave.");
}

}  // namespace motslam::bindings
