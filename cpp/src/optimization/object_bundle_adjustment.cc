#include "motslam/optimization/object_bundle_adjustment.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <set>

#include "motslam/geometry/chi_square.h"
#include "motslam/optimization/cost_functions.h"
#include "motslam/optimization/object_reprojection_error.h"
#include "motslam/optimization/pose_prior.h"
#include "motslam/optimization/se3_manifold.h"

namespace motslam {

SE3 object_detection_gauge(const std::map<long, SE3>& keyframe_poses,
                           const std::map<long, SE3>& keyframe_detections) {
  Eigen::Vector3d t_sum = Eigen::Vector3d::Zero();
  double sin_sum = 0.0, cos_sum = 0.0;
  int n = 0;
  for (const auto& [kf_id, T_wo] : keyframe_poses) {
    const auto it = keyframe_detections.find(kf_id);
    if (it == keyframe_detections.end()) continue;
    const SE3 D = T_wo.inverse() * it->second;
    const Eigen::Matrix3d R = D.rotation();
    t_sum += D.translation();
    // The yaw theta about y maximising sum trace(R_y(theta)^T R_k) (the chordal mean on the
    // rotations about y): R_y = [[c, 0, s], [0, 1, 0], [-s, 0, c]].
    sin_sum += R(0, 2) - R(2, 0);
    cos_sum += R(0, 0) + R(2, 2);
    ++n;
  }
  if (n == 0) return SE3();
  const double theta = std::atan2(sin_sum, cos_sum);
  Eigen::Matrix3d R_y;
  R_y << std::cos(theta), 0.0, std::sin(theta), 0.0, 1.0, 0.0, -std::sin(theta), 0.0,
      std::cos(theta);
  return SE3(R_y, t_sum / n);
}

void apply_object_gauge(ObjectState& object, const SE3& G) {
  const SE3 G_inv = G.inverse();
  for (auto& [kf_id, T_wo] : object.keyframe_poses) T_wo = T_wo * G;
  object.T_wo = object.T_wo * G;
  for (auto& [pid, point] : object.points) point->p_o = G_inv * point->p_o;
  object.velocity = G_inv.adjoint() * object.velocity;
}

ObjectGauge object_similarity_gauge(const Map& map, const std::map<long, SE3>& keyframe_poses,
                                    const std::map<long, SE3>& keyframe_detections,
                                    double scale_ridge) {
  ObjectGauge gauge;
  const SE3 rigid = object_detection_gauge(keyframe_poses, keyframe_detections);
  const SO3 g_R = rigid.so3();
  // Normal equations of x = [s, h] over the keyframes with a pose, a detection and a camera.
  Eigen::Matrix4d A = Eigen::Matrix4d::Zero();
  Eigen::Vector4d b = Eigen::Vector4d::Zero();
  int n = 0;
  for (const auto& [kf_id, T_wo] : keyframe_poses) {
    const auto det = keyframe_detections.find(kf_id);
    const auto kf = map.keyframe(kf_id);
    if (det == keyframe_detections.end() || !kf) continue;
    const SE3 T_co = kf->T_cw() * T_wo;
    const Eigen::Vector3d d = (kf->T_cw() * det->second).translation();
    const double w = 1.0 / std::max(1.0, d.squaredNorm());
    Eigen::Matrix<double, 3, 4> J;
    J.col(0) = T_co.translation();
    J.rightCols<3>() = T_co.rotation();
    A += w * J.transpose() * J;
    b += w * J.transpose() * d;
    ++n;
  }
  if (n == 0) {
    gauge.G = rigid;
    return gauge;
  }
  A(0, 0) += scale_ridge;
  b(0) += scale_ridge;
  const Eigen::Vector4d x = A.ldlt().solve(b);
  if (!x.allFinite()) {
    gauge.G = rigid;
    return gauge;
  }
  gauge.scale = std::clamp(x(0), 1.0 / 1.25, 1.25);
  // h = s g_t; with a clamped s, h is refitted for that s.
  Eigen::Vector3d h = x.tail<3>();
  if (gauge.scale != x(0)) {
    const Eigen::Matrix3d A_h = A.bottomRightCorner<3, 3>();
    h = A_h.ldlt().solve(b.tail<3>() - A.bottomLeftCorner<3, 1>() * gauge.scale);
  }
  gauge.G = SE3(g_R, h / gauge.scale);
  return gauge;
}

void apply_object_gauge(ObjectState& object, const Map& map, const ObjectGauge& gauge) {
  const double s = gauge.scale;
  const Eigen::Vector3d g_t = gauge.G.translation();
  const SO3 g_R = gauge.G.so3();
  for (auto& [kf_id, T_wo] : object.keyframe_poses) {
    const auto kf = map.keyframe(kf_id);
    if (!kf) {
      T_wo = T_wo * gauge.G;
      continue;
    }
    const SE3 T_co = kf->T_cw() * T_wo;
    const SE3 T_co_new(T_co.so3() * g_R, s * (T_co.translation() + T_co.rotation() * g_t));
    T_wo = kf->T_cw().inverse() * T_co_new;
  }
  object.T_wo = object.T_wo * gauge.G;
  for (auto& [pid, point] : object.points) {
    point->p_o = s * (g_R.inverse() * (point->p_o - g_t));
  }
  SE3::Tangent v = gauge.G.inverse().adjoint() * object.velocity;
  v.head<3>() *= s;
  object.velocity = v;
}

ObjectBundleAdjustment::ObjectBundleAdjustment(const Config& config, const Map& map,
                                               ObjectMap& objects)
    : config_(config), map_(map), objects_(objects) {}

void ObjectBundleAdjustment::collect(const KeyFrame& kf) {
  kf_id_ = kf.id();
  kf_frame_id_ = kf.frame_id();
  camera_keyframes_.clear();
  poses_.clear();
  points_.clear();
  observations_.clear();
  object_ids_.clear();
  stats_ = ObjectBaStats();

  // F': kf and the keyframes sharing an object with it.
  std::set<long> f_prime{kf.id()};
  for (long id : objects_.object_covisibles(kf.id())) f_prime.insert(id);
  for (auto it = f_prime.begin(); it != f_prime.end();) {
    const auto k = map_.keyframe(*it);
    it = (!k || k->bad()) ? f_prime.erase(it) : std::next(it);
  }
  const int max_keyframes = std::max(2, config_.object_ba_max_keyframes);
  std::set<long> cameras;
  for (int track_id : objects_.objects_of(kf.id())) {
    const ObjectState* object = objects_.find(track_id);
    if (!object) continue;
    // Its newest keyframes of F' with a pose.
    std::vector<long> selected;
    for (auto it = object->keyframe_poses.rbegin(); it != object->keyframe_poses.rend(); ++it) {
      if (static_cast<int>(selected.size()) >= max_keyframes) break;
      if (f_prime.count(it->first)) selected.push_back(it->first);
    }
    if (selected.size() < 2) continue;
    std::sort(selected.begin(), selected.end());
    // Points seen at least twice in them (once is no constraint on a free point).
    std::vector<std::pair<long, std::vector<std::pair<long, int>>>> point_obs;
    std::set<long> used_keyframes;
    for (const auto& [pid, point] : object->points) {
      if (!point || point->bad) continue;
      std::vector<std::pair<long, int>> seen;
      for (const auto& [kf_id, index] : point->observations) {
        if (!std::binary_search(selected.begin(), selected.end(), kf_id)) continue;
        if (index < 0 || index >= map_.keyframe(kf_id)->frame().size()) continue;
        seen.emplace_back(kf_id, index);
      }
      if (seen.size() < 2) continue;
      for (const auto& [kf_id, index] : seen) used_keyframes.insert(kf_id);
      point_obs.emplace_back(pid, std::move(seen));
    }
    if (point_obs.empty()) continue;

    bool any_detection = false;
    for (long kf_id : used_keyframes) any_detection |= object->keyframe_detections.count(kf_id) > 0;
    const bool prior_gauge = config_.object_ba_detection_prior && any_detection;
    std::map<long, int> pose_index;
    for (long kf_id : used_keyframes) {
      PoseBlock b;
      b.track_id = track_id;
      b.kf_id = kf_id;
      b.held = !prior_gauge && kf_id == *used_keyframes.begin();
      const auto det = object->keyframe_detections.find(kf_id);
      b.has_detection = det != object->keyframe_detections.end();
      if (b.has_detection) b.T_det = det->second;
      pose_index[kf_id] = static_cast<int>(poses_.size());
      poses_.push_back(b);
      if (!b.held) cameras.insert(kf_id);
    }
    for (const auto& [pid, seen] : point_obs) {
      const int point = static_cast<int>(points_.size());
      points_.push_back({track_id, pid});
      for (const auto& [kf_id, index] : seen) {
        Observation& o = observations_.emplace_back();
        o.pose = pose_index.at(kf_id);
        o.point = point;
        o.kf_id = kf_id;
        o.index = index;
        const Frame& f = map_.keyframe(kf_id)->frame();
        o.uv = f.uv(index);
        o.inv_sigma = std::sqrt(f.inv_sigma2(index));
      }
    }
    object_ids_.push_back(track_id);
  }
  camera_keyframes_.assign(cameras.begin(), cameras.end());
  stats_.objects = static_cast<int>(object_ids_.size());
  stats_.object_poses = static_cast<int>(poses_.size());
  stats_.points = static_cast<int>(points_.size());
  stats_.observations = static_cast<int>(observations_.size());
}

void ObjectBundleAdjustment::bind(double* pose_storage, double* point_storage,
                                  const std::function<double*(long)>& camera_pose) {
  camera_pose_ = camera_pose;
  identity_camera_ = pose_storage;
  SE3Manifold::to_params(SE3(), identity_camera_);
  for (size_t i = 0; i < poses_.size(); ++i) {
    PoseBlock& b = poses_[i];
    b.params = pose_storage + 7 * (i + 1);
    const SE3& T_wo = objects_.find(b.track_id)->keyframe_poses.at(b.kf_id);
    if (b.held) {
      SE3Manifold::to_params(map_.keyframe(b.kf_id)->T_cw() * T_wo, b.params);
    } else {
      SE3Manifold::to_params(T_wo, b.params);
    }
  }
  for (size_t i = 0; i < points_.size(); ++i) {
    PointBlock& b = points_[i];
    b.params = point_storage + 3 * i;
    Eigen::Map<Eigen::Vector3d>(b.params) =
        objects_.find(b.track_id)->points.at(b.point_id)->p_o;
  }
  for (auto& o : observations_) {
    o.camera = poses_[o.pose].held ? identity_camera_ : camera_pose_(o.kf_id);
    o.cost = std::make_unique<ObjectReprojectionError>(config_.camera, o.uv, o.inv_sigma);
    o.valid = std::isfinite(chi2_of(o));
  }
}

double ObjectBundleAdjustment::chi2_of(const Observation& o) const {
  const double* params[3] = {o.camera, poses_[o.pose].params, points_[o.point].params};
  double r[2] = {0.0, 0.0};
  if (!o.cost->Evaluate(params, r, nullptr)) return std::numeric_limits<double>::infinity();
  return r[0] * r[0] + r[1] * r[1];
}

ceres::CostFunction* ObjectBundleAdjustment::keep(ceres::CostFunction* prior) {
  priors_.emplace_back(prior);
  return prior;
}

void ObjectBundleAdjustment::add_residuals(BundleProblem& problem, double huber_delta) {
  problem.set_constant(identity_camera_);
  for (const auto& b : poses_) {
    if (b.held) problem.set_constant(b.params);
  }
  for (const auto& o : observations_) {
    if (!o.valid) continue;
    problem.add_residual(o.cost.get(), huber_delta,
                         {o.camera, poses_[o.pose].params, points_[o.point].params});
  }
  if (config_.object_ba_detection_prior) {
    const Matrix6d S = pose_sqrt_information(config_.object_prior_sigma_translation,
                                             config_.object_prior_sigma_rotation);
    for (const auto& b : poses_) {
      if (b.held || !b.has_detection || !problem.has_block(b.params)) continue;
      problem.add_residual(keep(SE3PriorError::Create(b.T_det, S)), 0.0, {b.params});
    }
  }
  if (config_.object_ba_smoothness_prior) {
    const Matrix6d S = pose_sqrt_information(config_.object_smoothness_sigma_translation,
                                             config_.object_smoothness_sigma_rotation);
    for (size_t i = 0; i + 2 < poses_.size(); ++i) {
      const PoseBlock &a = poses_[i], &b = poses_[i + 1], &c = poses_[i + 2];
      // A triple with the held pose (a T_co block, not T_wo) is left out.
      if (a.track_id != c.track_id || a.held) continue;
      if (!problem.has_block(a.params) || !problem.has_block(b.params) ||
          !problem.has_block(c.params)) {
        continue;
      }
      problem.add_residual(keep(ConstantVelocityError::Create(S)), 0.0,
                           {a.params, b.params, c.params});
    }
  }
}

void ObjectBundleAdjustment::classify(bool reset) {
  for (auto& o : observations_) {
    if (reset) o.valid = true;
    if (!o.valid) continue;
    const double chi2 = chi2_of(o);
    if (!(chi2 <= kChi2TwoDof)) o.valid = false;
  }
}

void ObjectBundleAdjustment::finish() {
  for (const auto& b : poses_) {
    ObjectState* object = objects_.find(b.track_id);
    if (!object) continue;  // erased by the object tracker during a threaded solve
    SE3 T = SE3Manifold::from_params(b.params);
    // The mapper has written the camera poses back before.
    if (b.held) T = map_.keyframe(b.kf_id)->T_cw().inverse() * T;
    object->keyframe_poses[b.kf_id] = T;
  }
  for (const auto& p : points_) {
    ObjectState* object = objects_.find(p.track_id);
    if (!object) continue;
    const auto it = object->points.find(p.point_id);
    if (it != object->points.end()) it->second->p_o = Eigen::Map<const Eigen::Vector3d>(p.params);
  }
  for (const auto& o : observations_) {
    if (o.valid) continue;
    const PointBlock& p = points_[o.point];
    ObjectState* found = objects_.find(p.track_id);
    if (!found) continue;
    ObjectState& object = *found;
    const auto it = object.points.find(p.point_id);
    if (it == object.points.end()) continue;
    const std::shared_ptr<ObjectPoint> point = it->second;
    if (point->observations.erase(o.kf_id) > 0) ++stats_.outliers;
    if (point->observations.empty()) objects_.erase_point(point);
  }
  for (int track_id : object_ids_) {
    ObjectState* found = objects_.find(track_id);
    if (!found) continue;
    ObjectState& object = *found;
    // Held pose: the gauge was arbitrary during the solve; with the detection prior it is not.
    bool any_held = false, has_kf = false;
    for (const auto& b : poses_) {
      if (b.track_id != track_id) continue;
      any_held |= b.held;
      has_kf |= b.kf_id == kf_id_;
    }
    if (any_held) {
      const ObjectGauge gauge =
          object_similarity_gauge(map_, object.keyframe_poses, object.keyframe_detections);
      apply_object_gauge(object, map_, gauge);
    }
    if (has_kf && object.frame_id == kf_frame_id_) {
      object.T_wo = object.keyframe_poses.at(kf_id_);
      object.has_pose = true;
      object.source = ObjectPoseSource::kOptimized;
    }
  }
}

}  // namespace motslam
