#include "motslam/slam/relocalizer.h"

#include <cmath>
#include <set>

#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>

#include "motslam/features/orb_matcher.h"
#include "motslam/map/map_point.h"
#include "motslam/slam/projection_search.h"

namespace motslam {

int optimize_frame_pose(const PoseOptimizer& optimizer, Frame& frame) {
  std::vector<PoseCorrespondence> corr;
  std::vector<int> index;
  for (int i = 0; i < frame.size(); ++i) {
    const auto& mp = frame.map_point(i);
    if (!usable(mp) || !frame.is_background(i)) continue;
    corr.push_back({frame.uv(i), mp->p_w(), frame.inv_sigma2(i)});
    index.push_back(i);
  }
  const PoseOptimizationResult r = optimizer.optimize(frame.T_cw(), corr);
  if (!r.success) return 0;
  frame.set_T_cw(r.T_cw);
  for (size_t k = 0; k < index.size(); ++k) {
    if (!r.inlier[k]) frame.clear_map_point(index[k]);
  }
  return r.num_inliers;
}

DepthAgreement depth_agreement(const Frame& frame, double tolerance, InlierSet set) {
  DepthAgreement a;
  for (int i = 0; i < frame.size(); ++i) {
    const auto& mp = frame.map_point(i);
    const bool counted =
        set == InlierSet::kBackground ? frame.is_background(i) : frame.label(i) == 0;
    if (!usable(mp) || !counted) continue;
    ++a.inliers;
    if (!frame.has_depth(i)) continue;
    ++a.with_depth;
    const double z = (frame.T_cw() * mp->p_w()).z();
    if (std::abs(z - frame.depth(i)) > tolerance * frame.depth(i)) ++a.inconsistent;
  }
  return a;
}

Relocalizer::Relocalizer(const Config& config) : config_(config), optimizer_(config.camera) {}

Relocalization Relocalizer::relocalize(
    Frame& frame, const std::vector<std::shared_ptr<KeyFrame>>& candidates) const {
  Relocalization best;
  const SE3 T_cw0 = frame.T_cw();
  std::set<long> tried;
  for (const auto& kf : candidates) {
    if (!kf || kf->bad() || !tried.insert(kf->id()).second) continue;
    Relocalization r;
    const bool ok = try_keyframe(frame, *kf, r);
    r.keyframes_tried = best.keyframes_tried + 1;
    if (ok) {
      r.success = true;
      r.keyframe_id = kf->id();
      return r;
    }
    if (r.matches > best.matches) {
      const int n = r.keyframes_tried;
      best = r;
      best.keyframes_tried = n;
    } else {
      best.keyframes_tried = r.keyframes_tried;
    }
  }
  frame.clear_map_points();
  frame.set_T_cw(T_cw0);
  return best;
}

bool Relocalizer::try_keyframe(Frame& frame, const KeyFrame& kf, Relocalization& out) const {
  frame.clear_map_points();
  const Frame& ref = kf.frame();
  // The keyframe's points against the frame's background keypoints.
  const KeypointSelection points = keypoints_with_points(ref);
  const KeypointSelection background = background_keypoints(frame);
  if (static_cast<int>(points.index.size()) < config_.relocalization_min_matches ||
      static_cast<int>(background.index.size()) < config_.relocalization_min_matches) {
    return false;
  }
  BruteForceParams params;
  params.ratio = config_.relocalization_ratio;
  const auto matches = match_brute_force(points.descriptors, points.keypoints,
                                         background.descriptors, background.keypoints, params);
  out.matches = static_cast<int>(matches.size());
  if (out.matches < config_.relocalization_min_matches) return false;

  // PnP RANSAC on the matches.
  std::vector<cv::Point3d> object;
  std::vector<cv::Point2d> image;
  for (const auto& m : matches) {
    const Eigen::Vector3d& p = ref.map_point(points.index[m.query])->p_w();
    object.emplace_back(p.x(), p.y(), p.z());
    const Eigen::Vector2d uv = frame.uv(background.index[m.train]);
    image.emplace_back(uv.x(), uv.y());
  }
  cv::Mat K;
  cv::eigen2cv(config_.camera.K(), K);
  cv::Mat rvec, tvec;
  std::vector<int> pnp_inliers;
  bool found = false;
  try {
    found = cv::solvePnPRansac(object, image, K, cv::noArray(), rvec, tvec, false,
                               config_.pnp_iterations,
                               static_cast<float>(config_.pnp_reprojection_error), 0.99,
                               pnp_inliers, cv::SOLVEPNP_EPNP);
  } catch (const cv::Exception&) {
    found = false;
  }
  out.pnp_inliers = static_cast<int>(pnp_inliers.size());
  if (!found || out.pnp_inliers < config_.pnp_min_inliers) return false;
  cv::Mat R_cv;
  cv::Rodrigues(rvec, R_cv);
  Eigen::Matrix3d R;
  Eigen::Vector3d t;
  cv::cv2eigen(R_cv, R);
  cv::cv2eigen(tvec, t);
  if (!R.allFinite() || !t.allFinite()) return false;
  frame.set_T_cw(SE3(R, t));
  for (int k : pnp_inliers) {
    const auto& m = matches[k];
    frame.set_map_point(background.index[m.train], ref.map_point(points.index[m.query]));
  }

  // ORB-SLAM's refinement: optimise, then grow by projection and optimise again.
  const int need = config_.relocalization_min_inliers;
  int good = optimize_frame_pose(optimizer_, frame);
  out.inliers = good;
  if (good < config_.pnp_min_inliers) return false;
  if (good < need) {
    const int added =
        search_by_projection(frame, kf, 10.0, kOrbThHigh, config_.camera, config_.orb);
    if (good + added >= need) {
      good = optimize_frame_pose(optimizer_, frame);
      if (good > 30 && good < need) {
        const int more = search_by_projection(frame, kf, 3.0, 64, config_.camera, config_.orb);
        if (good + more >= need) good = optimize_frame_pose(optimizer_, frame);
      }
    }
  }
  out.inliers = good;
  if (good < need) return false;
  // With depth, a pose at a repeated structure shows in the depths.
  if (config_.mode != Mode::kMono) {
    const DepthAgreement a = depth_agreement(frame, config_.depth_check_tolerance);
    if (a.with_depth >= config_.pnp_min_inliers &&
        a.inconsistent_fraction() > config_.depth_check_max_fraction) {
      return false;
    }
  }
  return true;
}

}  // namespace motslam
