#include "motslam/slam/tracker.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <utility>

#include "motslam/features/orb_matcher.h"
#include "motslam/map/map_point.h"
#include "motslam/slam/local_mapper.h"
#include "motslam/slam/mapping_thread.h"
#include "motslam/slam/projection_search.h"
#include "motslam/slam/two_view_initializer.h"

namespace motslam {

std::string tracking_state_name(TrackingState state) {
  switch (state) {
    case TrackingState::kOk:
      return "ok";
    case TrackingState::kLost:
      return "lost";
    case TrackingState::kRelocalized:
      return "relocalized";
    case TrackingState::kNewMap:
      return "new_map";
    case TrackingState::kInitializing:
    default:
      return "initializing";
  }
}

Tracker::Tracker(const Config& config, Map& map)
    : config_(config), map_(map), optimizer_(config.camera), relocalizer_(config) {}

std::optional<SE3> Tracker::predicted_T_cw() const {
  if (!last_frame_ || state_ == TrackingState::kInitializing) return std::nullopt;
  return has_velocity_ ? velocity_ * last_frame_->T_cw() : last_frame_->T_cw();
}

TrackResult Tracker::track(Frame& frame, const MapperStatus* mapper) {
  if (state_ == TrackingState::kInitializing || reinitializing_) return track_initializing(frame);
  TrackResult result;

  // The constant-velocity prediction: the pose a lost frame keeps.
  const SE3 predicted = has_velocity_ ? velocity_ * last_frame_->T_cw() : last_frame_->T_cw();
  const bool was_lost = state_ == TrackingState::kLost;
  bool ok = false, relocalized = false;
  if (has_velocity_) ok = track_motion_model(frame, velocity_ * last_frame_->T_cw()) && track_local_map(frame);
  const Eigen::Vector3d with_prior_T = frame.T_cw().translation();
  // The prior check: a wrong motion prior (repeated or skipped frames) still finds the far
  // points and keeps a pose metres off with few inliers (or, with depth, inliers at the wrong
  // depth). Other hypotheses are then tracked too and the best explained one is kept.
  if (ok && !was_lost && prior_suspicious(frame)) {
    Frame best = frame;
    int best_inliers = inliers_, best_score = prior_score(frame);
    auto best_visible = visible_points_;
    const int prior_inliers = inliers_;
    auto consider = [&]() {
      const int score = prior_score(frame);
      if (score > best_score) {
        best = frame;
        best_inliers = inliers_;
        best_score = score;
        best_visible = visible_points_;
      }
    };
    for (int k : {0, 2, 3, 4, -1}) {
      SE3 T = last_frame_->T_cw();
      for (int j = 0; j < k; ++j) T = velocity_ * T;
      if (k < 0) T = velocity_.inverse() * T;
      if (track_motion_model(frame, T) && track_local_map(frame)) consider();
    }
    // Relocalisation ignores the prior: on repetitive facades it can land a block away with
    // more inliers (a denser part of the map), so it must beat the hypotheses along the motion
    // clearly.
    frame.set_T_cw(last_frame_->T_cw());
    if (relocalize(frame) && track_local_map(frame)) {
      const int score = prior_score(frame);
      // Nor may it go back more than one frame's motion (a block behind on repeated facades).
      const Eigen::Vector3d step = frame.centre() - last_frame_->centre();
      const Eigen::Vector3d v =  // camera motion per frame, world frame
          (velocity_ * last_frame_->T_cw()).inverse().translation() - last_frame_->centre();
      const bool backwards = v.norm() > 1e-6 && step.dot(v.normalized()) < -v.norm();
      if (!backwards && score > config_.relocalization_margin * best_score) {
        best = frame;
        best_inliers = inliers_;
        best_score = score;
        best_visible = visible_points_;
      }
    }
    result.prior_rejected = (best.T_cw().translation() - with_prior_T).norm() > 0.0 ||
                            best_inliers != prior_inliers;
    frame = best;
    inliers_ = best_inliers;
    visible_points_ = best_visible;
  }
  if (!ok) {
    frame.set_T_cw(last_frame_->T_cw());
    ok = track_reference_keyframe(frame) && track_local_map(frame);
  }
  if (!ok) {
    frame.set_T_cw(last_frame_->T_cw());
    const long previous = last_relocalization_frame_id_;
    last_relocalization_frame_id_ = frame.id();  // the stricter local-map test applies
    ok = relocalize(frame) && track_local_map(frame);
    relocalized = ok;
    if (!ok) last_relocalization_frame_id_ = previous;
  }

  if (!ok) {
    handle_lost(frame, predicted, result);
    return result;
  }
  commit_counters(frame);
  state_ = TrackingState::kOk;
  result.state = (was_lost || relocalized) ? TrackingState::kRelocalized : TrackingState::kOk;
  // A frame placed by another hypothesis than the motion prior was repeated, skipped or jolted:
  // the velocity before it still predicts the next frame best.
  if (!result.prior_rejected && !relocalized) {
    velocity_ = frame.T_cw() * last_frame_->T_cw().inverse();
  }
  has_velocity_ = true;
  lost_frames_ = 0;
  last_inliers_ = background_inliers(frame);
  if (need_keyframe(frame, mapper, &result.interrupt_mapper)) {
    result.new_keyframe = create_keyframe(frame);
  }
  result.num_tracked = inliers_;
  last_frame_ = frame;
  return result;
}

void Tracker::handle_lost(Frame& frame, const SE3& predicted, TrackResult& result) {
  state_ = TrackingState::kLost;
  result.state = TrackingState::kLost;
  frame.set_T_cw(predicted);
  frame.clear_map_points();
  inliers_ = 0;
  ++lost_frames_;
  // The next frame is predicted from this one (the velocity is kept).
  last_frame_->set_T_cw(predicted);
  if (lost_frames_ < config_.relocalization_max_frames) return;
  if (uses_depth()) {
    if (frame.num_with_depth() < config_.init_min_depth_features) return;
    map_.reset();
    initialize(frame, predicted);
    result.new_keyframe = reference_kf_;
    result.state = TrackingState::kNewMap;
    result.num_tracked = inliers_;
    state_ = TrackingState::kOk;
    lost_frames_ = 0;
    last_inliers_ = background_inliers(frame);
    last_frame_ = frame;
    return;
  }
  // kMono: a new two-view initialisation from the next frames, anchored at their predictions.
  map_.reset();
  local_keyframes_.clear();
  local_points_.clear();
  reinitializing_ = true;
  set_init_reference(frame, predicted);
}

TrackResult Tracker::track_initializing(Frame& frame) {
  TrackResult result;
  SE3 anchor;
  if (reinitializing_) {
    anchor = has_velocity_ ? velocity_ * last_frame_->T_cw() : last_frame_->T_cw();
    frame.set_T_cw(anchor);
  }
  bool ok = false;
  if (uses_depth()) {
    ok = initialize(frame, anchor);
    if (ok) result.new_keyframe = reference_kf_;
  } else {
    ok = initialize_monocular(frame, anchor, result);
  }
  if (ok) {
    result.state = reinitializing_ ? TrackingState::kNewMap : TrackingState::kOk;
    state_ = TrackingState::kOk;
    reinitializing_ = false;
    lost_frames_ = 0;
    last_inliers_ = background_inliers(frame);
    last_frame_ = frame;
  } else if (reinitializing_) {
    result.state = TrackingState::kLost;
    frame.set_T_cw(anchor);
    frame.clear_map_points();
    last_frame_->set_T_cw(anchor);
    inliers_ = 0;
  } else {
    result.state = TrackingState::kInitializing;
  }
  result.num_tracked = ok ? inliers_ : 0;
  return result;
}

bool Tracker::initialize(Frame& frame, const SE3& anchor) {
  if (frame.num_with_depth() < config_.init_min_depth_features) return false;
  frame.clear_map_points();
  frame.set_T_cw(anchor);
  auto kf = map_.add_keyframe(frame);
  add_depth_points(*kf, frame, 0, true);
  reference_kf_ = kf;
  local_keyframes_ = {kf};
  last_keyframe_frame_id_ = frame.id();
  inliers_ = kf->num_tracked_points(1);
  return true;
}

void Tracker::set_init_reference(const Frame& frame, const SE3& T_cw) {
  init_reference_ = frame;
  init_reference_->clear_map_points();
  init_reference_T_cw_ = T_cw;
}

bool Tracker::initialize_monocular(Frame& frame, const SE3& anchor, TrackResult& result) {
  const int min_matches = config_.mono_init_min_matches;
  if (!init_reference_) {
    if (frame.size() > min_matches) set_init_reference(frame, anchor);
    return false;
  }
  const Frame& ref = *init_reference_;
  // Brute force (ratio 0.8, TH_LOW, rotation check) rather than ORB-SLAM's window search over
  // level-0 keypoints, which finds too few matches on KITTI's forward motion.
  const auto matches =
      match_brute_force(ref.descriptors(), ref.keypoints(), frame.descriptors(), frame.keypoints());
  if (frame.size() <= min_matches || static_cast<int>(matches.size()) < min_matches) {
    // Too little in common: this frame becomes the reference (ORB-SLAM resets the initialiser).
    if (frame.size() > min_matches) {
      set_init_reference(frame, anchor);
    } else {
      init_reference_.reset();
    }
    return false;
  }
  std::vector<double> level_sigma2(config_.orb.n_levels);
  for (int l = 0; l < config_.orb.n_levels; ++l) {
    level_sigma2[l] = std::pow(config_.orb.scale_factor, 2.0 * l);
  }
  TwoViewParams params;
  params.min_matches = min_matches;
  params.parallel = false;  // the step is single-threaded
  const TwoViewInitializer initializer(config_.camera, params);
  const TwoViewResult tv =
      initializer.initialize(ref.keypoints(), frame.keypoints(), matches, level_sigma2);
  if (!tv.ok()) return false;

  Frame ref_frame = ref;
  ref_frame.clear_map_points();
  ref_frame.set_T_cw(SE3());
  frame.clear_map_points();
  frame.set_T_cw(tv.T_cw);
  auto kf0 = map_.add_keyframe(ref_frame);
  auto kf1 = map_.add_keyframe(frame);
  for (size_t k = 0; k < matches.size(); ++k) {
    if (!tv.triangulated[k]) continue;
    const DescriptorMatch& m = matches[k];
    if (!ref.is_background(m.query) || !frame.is_background(m.train)) continue;
    auto mp = map_.add_point(tv.points_w[k], *kf0, m.query);
    map_.add_observation(mp, *kf1, m.train);
    map_.update_point(*mp);
  }
  map_.update_covisibility(*kf0);
  map_.update_covisibility(*kf1);
  // ORB-SLAM's global BA over the two keyframes (the first fixed), then the scale set again so
  // that the first keyframe's median depth is 1.
  LocalMapper(config_, map_).local_bundle_adjustment(*kf1);
  const double median = kf0->median_depth();
  if (median <= 0.0 || kf1->num_tracked_points(1) < config_.mono_init_min_points) {
    // Undo: erasing both keyframes erases their points; try again with this frame as reference.
    map_.erase_keyframe(kf1);
    map_.erase_keyframe(kf0);
    frame.clear_map_points();
    frame.set_T_cw(anchor);
    set_init_reference(frame, anchor);
    return false;
  }
  double s = 1.0 / median;
  const SE3 T1 = kf1->T_cw();
  // Re-initialising after a loss: the new map continues the trajectory. Its first keyframe
  // takes the reference frame's predicted pose, and the scale makes the baseline what the last
  // velocity predicts over the frames between the two views.
  SE3 T_rw;  // reference camera <- world (identity for the first map)
  if (reinitializing_) {
    T_rw = init_reference_T_cw_;
    const double expected =
        velocity_.translation().norm() * static_cast<double>(frame.id() - ref.id());
    const double baseline = T1.translation().norm() * s;
    if (has_velocity_ && expected > 1e-9 && baseline > 1e-12) s *= expected / baseline;
  }
  const SE3 T_wr = T_rw.inverse();
  kf0->set_T_cw(T_rw);
  kf1->set_T_cw(SE3(T1.rotation(), T1.translation() * s) * T_rw);
  for (int i = 0; i < kf0->frame().size(); ++i) {
    const auto& mp = kf0->frame().map_point(i);
    if (usable(mp)) mp->set_p_w(T_wr * (mp->p_w() * s));
  }
  for (const auto& [id, mp] : map_.points()) map_.update_point(*mp);
  // The frame continues from the second keyframe's state.
  frame.set_T_cw(kf1->T_cw());
  for (int i = 0; i < frame.size(); ++i) {
    const auto& mp = kf1->frame().map_point(i);
    if (usable(mp)) {
      frame.set_map_point(i, mp);
    } else {
      frame.clear_map_point(i);
    }
  }
  init_reference_.reset();
  reference_kf_ = kf1;
  local_keyframes_ = {kf1, kf0};
  last_keyframe_frame_id_ = frame.id();
  inliers_ = kf1->num_tracked_points(1);
  has_velocity_ = false;
  result.initial_keyframe = kf0;
  result.new_keyframe = kf1;
  return true;
}

void Tracker::add_depth_points(KeyFrame& kf, Frame& frame, int min_points, bool all) {
  std::vector<std::pair<float, int>> order;
  for (int i = 0; i < frame.size(); ++i) {
    if (frame.has_depth(i) && frame.is_background(i)) order.emplace_back(frame.depth(i), i);
  }
  std::sort(order.begin(), order.end());
  int n = 0;
  for (const auto& [d, i] : order) {
    if (!all && d > config_.close_depth && n > min_points) break;
    const auto& mp = kf.frame().map_point(i);
    if (!usable(mp) || mp->num_observations() == 0) {
      kf.frame().clear_map_point(i);
      auto p = map_.add_point(kf.frame().unproject(i), kf, i);
      p->set_from_depth(true);
      frame.set_map_point(i, p);
    }
    ++n;
  }
}

int Tracker::optimize_pose(Frame& frame) { return optimize_frame_pose(optimizer_, frame); }

bool Tracker::relocalize(Frame& frame) {
  std::vector<std::shared_ptr<KeyFrame>> candidates;
  if (reference_kf_ && !reference_kf_->bad() && map_.keyframe(reference_kf_->id())) {
    candidates.push_back(reference_kf_);
  }
  const auto& kfs = map_.keyframes();
  int n = 0;
  for (auto it = kfs.rbegin(); it != kfs.rend() && n < config_.relocalization_keyframes;
       ++it, ++n) {
    candidates.push_back(it->second);
  }
  const Relocalization r = relocalizer_.relocalize(frame, candidates);
  return r.success;
}

int Tracker::background_inliers(const Frame& frame) const {
  int n = 0;
  for (int i = 0; i < frame.size(); ++i) {
    const auto& mp = frame.map_point(i);
    if (usable(mp) && mp->num_observations() > 0 && frame.label(i) == 0) ++n;
  }
  return n;
}

// The check and the ranking look at the label-0 keypoints alone: along a row of identical
// parked cars (static objects, which do vote in the pose) a wrong motion prior finds a pose one
// car further on that the cars explain well and the true background does not. Without static
// objects every inlier is label 0 and these are the plain inlier counts.
bool Tracker::prior_suspicious(const Frame& frame) const {
  if (config_.prior_check_ratio <= 0.0) return false;
  if (background_inliers(frame) < config_.prior_check_ratio * last_inliers_) return true;
  if (!uses_depth()) return false;
  const DepthAgreement a =
      depth_agreement(frame, config_.depth_check_tolerance, InlierSet::kTrueBackground);
  return a.with_depth >= config_.min_pose_inliers &&
         a.inconsistent_fraction() > config_.depth_check_max_fraction;
}

int Tracker::prior_score(const Frame& frame) const {
  const int n = background_inliers(frame);
  if (!uses_depth()) return n;
  const DepthAgreement a =
      depth_agreement(frame, config_.depth_check_tolerance, InlierSet::kTrueBackground);
  return n - 2 * a.inconsistent;
}

bool Tracker::track_motion_model(Frame& frame, const SE3& prior) {
  frame.set_T_cw(prior);
  frame.clear_map_points();
  const double radius =
      uses_depth() ? config_.motion_search_radius : config_.motion_search_radius_mono;
  int n = search_by_projection(frame, *last_frame_, radius, config_.camera);
  if (n < config_.motion_min_matches) {
    frame.clear_map_points();
    n = search_by_projection(frame, *last_frame_, 2.0 * radius, config_.camera);
  }
  if (n < config_.motion_min_matches) return false;
  return optimize_pose(frame) >= config_.min_pose_inliers;
}

bool Tracker::track_reference_keyframe(Frame& frame) {
  if (!reference_kf_) return false;
  const Frame& ref = reference_kf_->frame();
  const KeypointSelection points = keypoints_with_points(ref);
  if (static_cast<int>(points.index.size()) < config_.reference_min_matches) return false;
  BruteForceParams params;  // ORB-SLAM's SearchByBoW: strict distance, ratio 0.7, rotation
  params.ratio = 0.7;
  const auto matches = match_brute_force(points.descriptors, points.keypoints,
                                         frame.descriptors(), frame.keypoints(), params);
  if (static_cast<int>(matches.size()) < config_.reference_min_matches) return false;
  frame.clear_map_points();
  int n = 0;
  for (const auto& m : matches) {
    if (!frame.is_background(m.train)) continue;
    frame.set_map_point(m.train, ref.map_point(points.index[m.query]));
    ++n;
  }
  if (n < config_.reference_min_matches) return false;
  return optimize_pose(frame) >= config_.min_pose_inliers;
}

void Tracker::update_local_map(const Frame& frame) {
  // Keyframes observing the frame's points, by shared count; the strongest is the reference.
  std::map<long, int> counts;
  for (int i = 0; i < frame.size(); ++i) {
    const auto& mp = frame.map_point(i);
    if (!usable(mp)) continue;
    for (const auto& [kf_id, idx] : mp->observations()) ++counts[kf_id];
  }
  std::vector<std::pair<int, long>> order;
  for (const auto& [id, c] : counts) order.emplace_back(-c, id);
  std::sort(order.begin(), order.end());
  local_keyframes_.clear();
  std::map<long, bool> in_local;
  for (const auto& [c, id] : order) {
    auto kf = map_.keyframe(id);
    if (!kf) continue;
    if (static_cast<int>(local_keyframes_.size()) >= config_.max_local_keyframes_tracking) break;
    local_keyframes_.push_back(kf);
    in_local[id] = true;
  }
  if (!local_keyframes_.empty()) reference_kf_ = local_keyframes_.front();
  // Their covisible neighbours.
  const size_t first_ring = local_keyframes_.size();
  for (size_t k = 0; k < first_ring; ++k) {
    for (long id : local_keyframes_[k]->best_covisibles(config_.local_map_neighbours)) {
      if (static_cast<int>(local_keyframes_.size()) >= config_.max_local_keyframes_tracking) break;
      if (in_local.count(id)) continue;
      if (auto kf = map_.keyframe(id)) {
        local_keyframes_.push_back(kf);
        in_local[id] = true;
      }
    }
  }
  local_points_.clear();
  for (const auto& kf : local_keyframes_) {
    const Frame& f = kf->frame();
    for (int i = 0; i < f.size(); ++i) {
      const auto& mp = f.map_point(i);
      if (!usable(mp) || mp->last_local_map_frame == search_stamp_) continue;
      mp->last_local_map_frame = search_stamp_;
      local_points_.push_back(mp);
    }
  }
}

int Tracker::search_local_points(Frame& frame) {
  visible_points_.clear();
  for (int i = 0; i < frame.size(); ++i) {
    const auto& mp = frame.map_point(i);
    if (!usable(mp)) continue;
    visible_points_.push_back(mp);
    mp->last_seen_frame = search_stamp_;
  }
  std::vector<std::shared_ptr<MapPoint>> candidates;
  for (const auto& mp : local_points_) {
    if (mp->last_seen_frame != search_stamp_ && !mp->bad()) candidates.push_back(mp);
  }
  return search_by_projection(frame, candidates, config_.local_search_radius, config_.camera,
                              config_.orb, &visible_points_);
}

bool Tracker::track_local_map(Frame& frame) {
  ++search_stamp_;
  update_local_map(frame);
  search_local_points(frame);
  optimize_pose(frame);
  inliers_ = 0;
  for (int i = 0; i < frame.size(); ++i) {
    const auto& mp = frame.map_point(i);
    if (usable(mp) && mp->num_observations() > 0 && frame.is_background(i)) ++inliers_;
  }
  // Shortly after a relocalisation ORB-SLAM asks for more (50 inliers).
  const long max_frames = std::max(1L, std::lround(config_.fps));
  const bool recent = frame.id() < last_relocalization_frame_id_ + max_frames;
  const int need = recent ? std::max(config_.min_tracked_inliers, config_.relocalization_min_inliers)
                          : config_.min_tracked_inliers;
  return inliers_ >= need;
}

void Tracker::commit_counters(const Frame& frame) {
  for (const auto& mp : visible_points_) {
    if (!mp->bad()) mp->increase_visible();
  }
  for (int i = 0; i < frame.size(); ++i) {
    const auto& mp = frame.map_point(i);
    if (usable(mp)) mp->increase_found();
  }
}

bool Tracker::need_keyframe(const Frame& frame, const MapperStatus* mapper,
                            bool* interrupt) const {
  if (!reference_kf_) return true;
  const int n_kfs = map_.num_keyframes();
  // ORB-SLAM counts a depth observation twice (nMinObs 3 = two keyframes); we count keyframes,
  // in kMono too: without point fusion few points reach ORB-SLAM's three monocular observations,
  // and that rule starved KITTI of keyframes (tracking lost after 43 frames of seq06).
  const int min_obs = n_kfs <= 2 ? 1 : 2;
  const int ref_matches = reference_kf_->num_tracked_points(min_obs);
  int tracked_close = 0, untracked_close = 0;
  if (uses_depth()) {
    for (int i = 0; i < frame.size(); ++i) {
      if (!frame.has_depth(i) || frame.depth(i) >= config_.close_depth ||
          !frame.is_background(i)) {
        continue;
      }
      if (usable(frame.map_point(i))) {
        ++tracked_close;
      } else {
        ++untracked_close;
      }
    }
  }
  const bool need_close =
      tracked_close < config_.close_tracked_min && untracked_close > config_.close_untracked_min;
  double ratio = uses_depth() ? config_.keyframe_ratio : config_.keyframe_ratio_mono;
  if (n_kfs < 2) ratio = 0.4;
  const long max_frames = std::max(1L, std::lround(config_.fps));
  // An inline mapper is always idle: ORB-SLAM's c1b ("mapper idle and mMinFrames passed")
  // becomes a least number of frames between keyframes; a mapping thread must be idle too.
  const bool mapper_idle = !mapper || mapper->idle;
  const int min_frames = uses_depth() ? config_.keyframe_min_frames : config_.keyframe_min_frames_mono;
  const bool c1a = frame.id() >= last_keyframe_frame_id_ + max_frames;
  const bool c1b = frame.id() >= last_keyframe_frame_id_ + min_frames && mapper_idle;
  // ORB-SLAM's c1c (tracking weak) with depth; monocular frames keep the keyframe spacing
  // only while they track at least keyframe_urgent_ratio of the reference keyframe's points.
  const bool c1c = uses_depth() ? (inliers_ < 0.25 * ref_matches || need_close)
                                : inliers_ < config_.keyframe_urgent_ratio_mono * ref_matches;
  const bool c2 = (inliers_ < ratio * ref_matches || need_close) && inliers_ > 15;
  if (!((c1a || c1b || c1c) && c2)) return false;
  if (mapper_idle) return true;
  // ORB-SLAM: interrupt the BA; with depth queue up to 3 keyframes, monocular waits.
  *interrupt = true;
  return uses_depth() && mapper->queued < MappingThread::kQueueCapacity;
}

std::shared_ptr<KeyFrame> Tracker::create_keyframe(Frame& frame) {
  auto kf = map_.add_keyframe(frame);
  // kMono (and later kMotslam) triangulate in the local mapper instead.
  if (uses_depth()) add_depth_points(*kf, frame, config_.keyframe_min_new_points, false);
  reference_kf_ = kf;
  last_keyframe_frame_id_ = frame.id();
  return kf;
}

}  // namespace motslam
