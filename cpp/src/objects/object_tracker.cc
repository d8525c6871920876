#include "motslam/objects/object_tracker.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <optional>
#include <set>

#include "motslam/geometry/box3d.h"
#include "motslam/features/orb_matcher.h"

namespace motslam {

namespace {

/// Points of an object with no size yet must lie within this distance (m) of its origin.
constexpr double kNoDimsRadius = 3.0;
/// Best descriptor distance against the second best (ORB-SLAM's projection search).
constexpr double kMatchRatio = 0.8;
/// Point culling: after this many frames where it was visible, a point matched in fewer than
/// kCullFoundRatio of them is erased.
constexpr int kCullMinVisible = 5;
constexpr double kCullFoundRatio = 0.25;
/// Fallback time step (s) between frames without usable timestamps.
constexpr double kDefaultDt = 0.1;
// The constant-velocity prediction looks at most this far ahead (s): after a long gap in the
// timestamps a car's old velocity says nothing, and velocity * dt could overflow SE3::exp.
constexpr double kMaxPredictionDt = 2.0;

// The output fusion's uncertainties (fuse_detection_centre), fitted on the oracle inputs
// (docs/experiments.md, Output fusion: how far to trust points and detections): the detection's
// are detection_centre_sigmas'; the points' sd is (kPointsSigma + kPointsSigmaRange * range) at
// kPointsSigmaCount inliers, growing as 1 / sqrt(inliers).
constexpr double kPointsSigma = 0.3;
constexpr double kPointsSigmaRange = 0.03;
constexpr double kPointsSigmaCount = 50.0;
/// The points' sd of a pose refined by the object BA, relative to a tracked one.
constexpr double kOptimizedSigmaScale = 0.5;

bool measured(ObjectPoseSource s) {
  return s == ObjectPoseSource::kDetection || s == ObjectPoseSource::kPoints ||
         s == ObjectPoseSource::kOptimized;
}

}  // namespace

Eigen::Vector3d median_dims(const std::vector<Eigen::Vector3d>& dims) {
  Eigen::Vector3d out = Eigen::Vector3d::Zero();
  if (dims.empty()) return out;
  for (int k = 0; k < 3; ++k) {
    std::vector<double> v;
    v.reserve(dims.size());
    for (const auto& d : dims) v.push_back(d(k));
    std::sort(v.begin(), v.end());
    const size_t n = v.size();
    out(k) = n % 2 == 1 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
  }
  return out;
}

std::vector<bool> smooth_depth_flags(const Frame& frame, const cv::Mat& depth, int radius,
                                     double ratio, double min_depth, double max_depth,
                                     bool only_labelled) {
  std::vector<bool> out(static_cast<size_t>(frame.size()), false);
  if (depth.empty() || depth.type() != CV_32FC1) return out;
  const int w = depth.cols, h = depth.rows;
  for (int i = 0; i < frame.size(); ++i) {
    if (!frame.has_depth(i) || (only_labelled && frame.label(i) <= 0)) continue;
    const double d = frame.depth(i);
    const int u0 = static_cast<int>(std::lround(frame.uv(i).x()));
    const int v0 = static_cast<int>(std::lround(frame.uv(i).y()));
    bool smooth = true;
    for (int v = std::max(0, v0 - radius); smooth && v <= std::min(h - 1, v0 + radius); ++v) {
      const float* row = depth.ptr<float>(v);
      for (int u = std::max(0, u0 - radius); u <= std::min(w - 1, u0 + radius); ++u) {
        const double z = row[u];
        if (!std::isfinite(z) || z <= min_depth || z > max_depth) continue;
        if (std::abs(z - d) > ratio * d) {
          smooth = false;
          break;
        }
      }
    }
    out[static_cast<size_t>(i)] = smooth;
  }
  return out;
}

SE3 fuse_detection_centre(const SE3& T_wo_points, int num_points, const SE3& T_wo_detection,
                          const Eigen::Vector3d& camera_w, double depth_sigma,
                          double points_sigma_scale) {
  const Eigen::Vector3d c_p = T_wo_points.translation();
  const Eigen::Vector3d c_d = T_wo_detection.translation();
  const Eigen::Vector3d ray_w = c_d - camera_w;
  const double range = ray_w.norm();
  if (!(range > 0.0) || !(depth_sigma > 0.0) || !(points_sigma_scale > 0.0)) return T_wo_points;
  const Eigen::Vector3d u = ray_w / range;
  const DetectionCentreSigmas sd =
      detection_centre_sigmas(range, depth_sigma, kDetectionLateralRatio, kMinDetectionSigma);
  const Eigen::Matrix3d uu = u * u.transpose();
  // Information matrices: the detection's, anisotropic about the ray; the points', isotropic.
  const Eigen::Matrix3d W_d =
      uu / (sd.along * sd.along) + (Eigen::Matrix3d::Identity() - uu) / (sd.across * sd.across);
  const double s_p = points_sigma_scale * (kPointsSigma + kPointsSigmaRange * range) *
                     std::sqrt(kPointsSigmaCount / std::max(1, num_points));
  const Eigen::Matrix3d W_p = Eigen::Matrix3d::Identity() / (s_p * s_p);
  const Eigen::Vector3d c = (W_d + W_p).ldlt().solve(W_d * c_d + W_p * c_p);
  return SE3(T_wo_points.rotation(), c);
}

ObjectTracker::ObjectTracker(const Config& config, ObjectMap& objects)
    : config_(config),
      objects_(objects),
      optimizer_(config.camera, object_pose_options(config)),
      standing_(standing_object_fusion_options(config)) {}

void ObjectTracker::reset() {
  results_.clear();
  smooth_.clear();
  velocity_known_.clear();
  standing_.clear();
  frame_id_ = -1;
  created_points_ = 0;
}

void ObjectTracker::track(const Frame& frame, const cv::Mat& depth,
                          const std::vector<ObjectMeasurement>& measurements) {
  frame_id_ = frame.id();
  results_.clear();
  smooth_ = smooth_depth_flags(frame, depth, config_.object_depth_edge_radius_px,
                               config_.object_depth_edge_ratio, config_.min_depth,
                               config_.max_depth);
  // Objects whose track is gone.
  std::set<int> live;
  for (const auto& m : measurements) live.insert(m.track_id);
  std::vector<int> dead;
  for (const auto& [id, o] : objects_.objects()) {
    if (live.count(id) == 0) dead.push_back(id);
  }
  for (int id : dead) {
    objects_.erase_object(id);
    velocity_known_.erase(id);
  }
  standing_.retain(live);

  for (const auto& m : measurements) {
    if (!m.confirmed) continue;
    ObjectState* object = objects_.find(m.track_id);
    if (!object) object = &objects_.add_object(m.track_id, m.label);
    update_object(*object, m, frame);
  }
}

const SE3* ObjectTracker::fused_output(int track_id) const {
  const auto it = results_.find(track_id);
  return it != results_.end() && it->second.T_wo_output ? &*it->second.T_wo_output : nullptr;
}

void ObjectTracker::fuse_outputs(const SE3& T_cw) {
  const SE3 T_wc = T_cw.inverse();
  for (auto& [track_id, r] : results_) {
    r.T_wo_output.reset();
    if (!r.T_co_detection) continue;
    const ObjectState* object = objects_.find(track_id);
    if (!object || !object->has_pose || object->frame_id != frame_id_) continue;
    const SE3 T_wo_detection = T_wc * *r.T_co_detection;
    standing_.add(track_id, object->timestamp, T_wo_detection.translation(), T_wc.translation());
    if (object->source == ObjectPoseSource::kDetection) {
      const auto centre = standing_.fused_centre(track_id, T_wc.translation());
      if (centre) r.T_wo_output = SE3(T_wo_detection.rotation(), *centre);
      continue;
    }
    if (!config_.object_output_fusion) continue;
    if (object->source != ObjectPoseSource::kPoints &&
        object->source != ObjectPoseSource::kOptimized) {
      continue;
    }
    const double scale =
        object->source == ObjectPoseSource::kOptimized ? kOptimizedSigmaScale : 1.0;
    r.T_wo_output = fuse_detection_centre(object->T_wo, object->num_tracked_points,
                                          T_wo_detection, T_wc.translation(),
                                          config_.object_detection_depth_sigma, scale);
  }
}

int ObjectTracker::search(
    const ObjectState& object, const Frame& frame, const SE3& T_co,
    std::vector<std::pair<std::shared_ptr<ObjectPoint>, int>>& matches) const {
  matches.clear();
  const PinholeCamera& cam = frame.camera();
  const double r = config_.object_search_radius_px;
  const double max_radius = r * frame.scale_factor(std::max(0, frame.orb().n_levels - 1));
  // An object point has no distance range to predict its level from: each keypoint of the
  // object is a candidate within r times its own level's scale, and the ratio test looks at
  // every level.
  ProjectionSearchParams params;
  params.max_distance = kOrbThHigh;
  params.ratio = kMatchRatio;
  params.ratio_same_octave_only = false;
  std::vector<std::shared_ptr<ObjectPoint>> found_points;
  std::vector<DescriptorMatch> found;
  int visible = 0;
  for (const auto& [id, p] : object.points) {
    if (p->bad) continue;
    const Eigen::Vector3d p_c = T_co * p->p_o;
    if (!(p_c.z() > 0.0)) continue;
    const Eigen::Vector2d uv = cam.project(p_c);
    if (!cam.in_image(uv)) continue;
    ++visible;
    std::vector<int> candidates;
    for (int j : frame.grid().in_radius(uv.x(), uv.y(), max_radius)) {
      if (frame.label(j) != object.track_id) continue;
      if ((frame.uv(j) - uv).norm() > r * frame.scale_factor(frame.octave(j))) continue;
      candidates.push_back(j);
    }
    // Queries are numbered in point id order, so a tie for a keypoint goes to the lower id.
    const std::optional<DescriptorMatch> m =
        best_projection_match(static_cast<int>(found_points.size()),
                              p->descriptor.ptr<std::uint8_t>(), candidates, frame.grid(),
                              frame.descriptors(), params);
    if (!m) continue;
    found.push_back(*m);
    found_points.push_back(p);
  }
  for (const DescriptorMatch& m : unique_by_train(std::move(found))) {
    matches.emplace_back(found_points[m.query], m.train);
  }
  return visible;
}

void ObjectTracker::update_object(ObjectState& object, const ObjectMeasurement& m,
                                  const Frame& frame) {
  ObjectFrameResult& result = results_[m.track_id];
  result.detected = m.detected;
  const SE3 T_wc = frame.T_wc();
  const SE3& T_cw = frame.T_cw();
  double dt = frame.timestamp() - object.timestamp;
  if (!(dt > 0.0)) dt = kDefaultDt;

  std::optional<SE3> predicted;
  if (object.has_pose) {
    predicted = object.T_wo * SE3::exp(object.velocity * std::min(dt, kMaxPredictionDt));
  }
  if (m.detected && m.box3d) {
    const Box3d box = Box3d::from_vector(*m.box3d);
    SE3 T_wo_det = T_wc * box.pose();
    // A box is symmetric: detectors flip headings. Keep the one nearer the prediction.
    if (predicted && predicted->rotation().col(0).dot(T_wo_det.rotation().col(0)) < 0.0) {
      T_wo_det = T_wo_det * SE3(rot_y(M_PI), Eigen::Vector3d::Zero());
    }
    result.T_wo_detection = T_wo_det;
    result.T_co_detection = T_cw * T_wo_det;
    object.measured_dims.push_back(box.dims());
    object.dims = median_dims(object.measured_dims);
  }

  // Object-pose-guided association from the detection and from the prediction.
  std::vector<std::pair<std::shared_ptr<ObjectPoint>, int>> matches;
  SE3 T_wo_init;
  bool have_init = false;
  if (!object.points.empty()) {
    std::vector<SE3> inits;
    if (result.T_wo_detection) inits.push_back(*result.T_wo_detection);
    if (predicted) inits.push_back(*predicted);
    std::vector<std::pair<std::shared_ptr<ObjectPoint>, int>> trial;
    for (const SE3& init : inits) {
      search(object, frame, T_cw * init, trial);
      if (!have_init || trial.size() > matches.size()) {
        matches = trial;
        T_wo_init = init;
        have_init = true;
      }
    }
    // Visible counters: the points that projected into the image from the chosen pose.
    if (have_init) {
      const SE3 T_co = T_cw * T_wo_init;
      for (auto& [id, p] : object.points) {
        if (p->bad) continue;
        const Eigen::Vector3d p_c = T_co * p->p_o;
        if (!(p_c.z() > 0.0)) continue;
        if (frame.camera().in_image(frame.camera().project(p_c))) ++p->visible;
      }
    }
  }
  result.num_matches = static_cast<int>(matches.size());

  // The pose: points, else detection, else prediction.
  std::optional<SE3> estimate;
  ObjectPoseSource source = ObjectPoseSource::kNone;
  std::vector<std::pair<std::shared_ptr<ObjectPoint>, int>> inliers;
  const int min_points = std::max(3, config_.object_min_points_pose);
  if (static_cast<int>(matches.size()) >= min_points) {
    std::vector<PoseCorrespondence> corr;
    corr.reserve(matches.size());
    for (const auto& [p, kp] : matches) {
      corr.push_back({frame.uv(kp), p->p_o, frame.inv_sigma2(kp)});
    }
    const PoseOptimizationResult r = optimizer_.optimize(T_cw * T_wo_init, corr);
    for (size_t k = 0; k < matches.size(); ++k) {
      if (r.passes_run > 0 && r.inlier[k]) inliers.push_back(matches[k]);
    }
    if (r.success && r.num_inliers >= min_points) {
      estimate = T_wc * r.T_cw;
      source = ObjectPoseSource::kPoints;
    }
  } else {
    inliers = matches;  // too few to verify by a pose: kept as matched
  }
  if (!estimate && result.T_wo_detection) {
    estimate = result.T_wo_detection;
    source = ObjectPoseSource::kDetection;
  }
  if (!estimate && predicted) {
    estimate = predicted;
    source = ObjectPoseSource::kPredicted;
  }

  for (const auto& [p, kp] : inliers) {
    ++p->found;
    p->last_seen_frame = frame.id();
    result.inliers.emplace_back(p->id, kp);
  }
  object.num_tracked_points = static_cast<int>(inliers.size());

  if (!estimate) {
    object.source = ObjectPoseSource::kNone;
    object.frame_id = frame.id();
    object.timestamp = frame.timestamp();
    return;
  }
  // Velocity between two measured estimates (detection, points or object BA), exponentially
  // smoothed; pairing only estimates of one kind measured worse (docs/experiments.md, Object
  // velocity between estimates of one kind, tried and dropped).
  if (object.has_pose && measured(object.source) && source != ObjectPoseSource::kPredicted) {
    const SE3::Tangent xi = (object.T_wo.inverse() * *estimate).log() / dt;
    // The first measurement is taken as it is.
    const double a =
        velocity_known_.insert(object.track_id).second ? 1.0 : config_.object_velocity_smoothing;
    object.velocity = a * xi + (1.0 - a) * object.velocity;
  }
  object.T_wo = *estimate;
  object.has_pose = true;
  object.source = source;
  object.frame_id = frame.id();
  object.timestamp = frame.timestamp();
}

void ObjectTracker::cull_points(ObjectState& object) {
  std::vector<std::shared_ptr<ObjectPoint>> bad;
  for (const auto& [id, p] : object.points) {
    if (p->bad || (p->visible >= kCullMinVisible && p->found < kCullFoundRatio * p->visible)) {
      bad.push_back(p);
    }
  }
  for (const auto& p : bad) objects_.erase_point(p);
}

namespace {

/// Whether p_o lies in the box of half extents `half` (x, y, z), or within kNoDimsRadius of the
/// origin when the object has no size yet.
bool in_box(const Eigen::Vector3d& p_o, const Eigen::Vector3d& half, bool has_dims) {
  return has_dims ? (p_o.cwiseAbs().array() <= half.array()).all() : p_o.norm() <= kNoDimsRadius;
}

}  // namespace

void ObjectTracker::process_keyframe(const KeyFrame& kf) {
  created_points_ = 0;
  if (kf.frame_id() != frame_id_) return;
  const Frame& frame = kf.frame();
  std::set<int> observed;
  for (const auto& [track_id, r] : results_) {
    ObjectState* object = objects_.find(track_id);
    if (!object || !object->has_pose || !r.detected) continue;
    std::vector<bool> taken(static_cast<size_t>(frame.size()), false);
    for (const auto& [point_id, kp] : r.inliers) {
      auto it = object->points.find(point_id);
      if (it == object->points.end()) continue;
      it->second->observations[kf.id()] = kp;
      taken[static_cast<size_t>(kp)] = true;
    }
    cull_points(*object);
    // Points and poses must share one object frame: a pose taken from this frame's detection
    // (the points did not give one) is not the frame the existing points were lifted in, so
    // the object starts its points and keyframe poses again from this keyframe.
    if (object->source == ObjectPoseSource::kDetection && !object->points.empty()) {
      std::vector<std::shared_ptr<ObjectPoint>> old;
      for (const auto& [id, p] : object->points) old.push_back(p);
      for (const auto& p : old) objects_.erase_point(p);
      std::fill(taken.begin(), taken.end(), false);
      // Its keyframe poses were in that frame too (the object BA's gauge averages them).
      object->keyframe_poses.clear();
      object->keyframe_detections.clear();
    }
    // Foreground point creation from depth, in the object frame: the object's labelled
    // keypoints not matched yet, where the depth is smooth, inside the box.
    std::vector<int> candidates;
    std::vector<Eigen::Vector3d> candidates_w;
    for (int i = 0; i < frame.size(); ++i) {
      if (frame.label(i) != track_id || taken[static_cast<size_t>(i)] || !frame.has_depth(i)) {
        continue;
      }
      if (static_cast<size_t>(i) >= smooth_.size() || !smooth_[static_cast<size_t>(i)]) continue;
      candidates.push_back(i);
      candidates_w.push_back(frame.unproject(i));
    }
    const bool has_dims = (object->dims.array() > 0.0).all();
    const Eigen::Vector3d half =
        0.5 * Eigen::Vector3d(object->dims(2), object->dims(0), object->dims(1)) +
        Eigen::Vector3d::Constant(config_.object_box_margin);  // x: l, y: h, z: w
    object->keyframe_poses[kf.id()] = object->T_wo;
    if (r.T_wo_detection) object->keyframe_detections[kf.id()] = *r.T_wo_detection;
    const SE3 T_ow = object->T_wo.inverse();
    for (size_t k = 0; k < candidates.size(); ++k) {
      const Eigen::Vector3d p_o = T_ow * candidates_w[k];
      if (!in_box(p_o, half, has_dims)) continue;
      const int i = candidates[k];
      objects_.add_point(*object, p_o, frame.descriptor(i), kf.id(), i);
      ++created_points_;
    }
    observed.insert(track_id);
  }
  objects_.set_keyframe_objects(kf.id(), observed);
}

}  // namespace motslam
