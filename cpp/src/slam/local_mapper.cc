#include "motslam/slam/local_mapper.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <stdexcept>
#include <string>
#include <utility>

#include <Eigen/LU>

#include "motslam/features/orb_matcher.h"
#include "motslam/geometry/chi_square.h"
#include "motslam/geometry/so3.h"
#include "motslam/geometry/triangulation.h"
#include "motslam/map/map_point.h"
#include "motslam/optimization/local_bundle_adjustment.h"
#include "motslam/slam/projection_search.h"

namespace motslam {

LocalMapper::LocalMapper(const Config& config, Map& map, ObjectMap* objects)
    : config_(config), map_(map), objects_(objects) {
  config.check();  // max_keyframes must leave the local BA's window alone
}

void LocalMapper::process(const std::shared_ptr<KeyFrame>& kf, const MapSharing* sharing) {
  const auto t0 = std::chrono::steady_clock::now();
  stats_ = LocalMappingStats();
  auto done = [&] {
    stats_.seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  };
  auto in_map = [&] { return map_.keyframe(kf->id()) == kf; };
  if (sharing && !in_map()) {
    stats_.discarded = 1;
    return done();
  }
  process_new_keyframe(*kf);
  cull_recent_points(*kf);
  if (config_.mode != Mode::kRgbd && !create_new_points(*kf, sharing)) {
    stats_.discarded = 1;
    return done();
  }
  const bool waiting = sharing && sharing->queued && sharing->queued->load() > 0;
  if (waiting) {
    stats_.skipped_bas = 1;
  } else {
    if (config_.fuse_points) search_in_neighbours(*kf);
    local_bundle_adjustment(*kf, sharing);
    if (stats_.discarded) return done();
    cull_keyframes(*kf);
  }
  bound_keyframes(*kf);
  done();
}

void LocalMapper::process_new_keyframe(KeyFrame& kf) {
  Frame& f = kf.frame();
  for (int i = 0; i < f.size(); ++i) {
    const auto mp = f.map_point(i);
    if (!mp) continue;
    if (mp->bad()) {
      f.clear_map_point(i);
      continue;
    }
    const auto it = mp->observations().find(kf.id());
    if (it == mp->observations().end()) {
      map_.add_observation(mp, kf, i);
      map_.update_point(*mp);
    } else if (it->second != i) {
      f.clear_map_point(i);  // a second keypoint matched to the same point
    } else if (mp->first_keyframe_id() == kf.id()) {
      recent_points_.push_back(mp);
    }
  }
  map_.update_covisibility(kf);
}

void LocalMapper::cull_recent_points(const KeyFrame& kf) {
  std::vector<std::shared_ptr<MapPoint>> keep;
  for (const auto& mp : recent_points_) {
    if (mp->bad()) continue;
    const long age = kf.id() - mp->first_keyframe_id();
    if (mp->found_ratio() < config_.cull_found_ratio ||
        (age >= 2 && mp->num_observations() < config_.cull_min_observations)) {
      map_.erase_point(mp);
      ++stats_.culled_points;
    } else if (age < 3) {
      keep.push_back(mp);
    }
  }
  recent_points_ = std::move(keep);
}

bool LocalMapper::create_new_points(KeyFrame& kf, const MapSharing* sharing) {
  const bool mono = config_.mode == Mode::kMono;
  const PinholeCamera& cam = config_.camera;
  const Eigen::Matrix3d K = cam.K();
  const Eigen::Matrix3d K_inv = K.inverse();
  const double scale_factor = config_.orb.scale_factor;
  const Frame& f1 = kf.frame();
  const Eigen::Vector3d c1 = f1.centre();
  // The searches read copies of the features (a cv::Mat copy shares its data): in thread mode
  // they run without the map lock, and a new map (Map::reset) would free the frames meanwhile.
  const std::vector<cv::KeyPoint> keypoints1 = f1.keypoints();
  const cv::Mat descriptors1 = f1.descriptors();
  TriangulationSearchParams search;
  search.scale_factor = scale_factor;
  TriangulationParams tparams;
  tparams.ratio_factor = kScaleConsistencySlack * scale_factor;
  auto unmatched = [](const Frame& f) {
    std::vector<int> out;
    for (int i = 0; i < f.size(); ++i) {
      const auto& mp = f.map_point(i);
      if (!usable(mp) && f.is_background(i)) out.push_back(i);
    }
    return out;
  };
  auto view_of = [&](const Frame& f, int i) {
    TriangulationView v;
    v.T_cw = f.T_cw();
    v.uv = f.uv(i);
    v.scale = f.scale_factor(f.octave(i));
    v.sigma2 = v.scale * v.scale;
    if (!mono && config_.virtual_baseline > 0.0 && f.has_depth(i)) {
      v.cos_stereo = stereo_parallax_cosine(config_.virtual_baseline, f.depth(i));
    }
    return v;
  };
  // ORB-SLAM takes 10 neighbours for monocular and stereo/RGB-D alike (20 with an IMU).
  for (long id : kf.best_covisibles(10)) {
    auto kf2 = map_.keyframe(id);
    if (!kf2 || kf2->bad()) continue;
    const Frame& f2 = kf2->frame();
    const double baseline = (f2.centre() - c1).norm();
    if (mono) {
      const double median = kf2->median_depth();
      if (median <= 0.0 || baseline / median < 0.01) continue;
    } else if (baseline < config_.virtual_baseline) {
      continue;
    }
    // F21 maps pixels of kf to epipolar lines of kf2: x2^T F21 x1 = 0.
    const SE3 T21 = f2.T_cw() * f1.T_cw().inverse();
    const Eigen::Matrix3d R21 = T21.rotation();
    const Eigen::Matrix3d F21 = K_inv.transpose() * SO3::hat(T21.translation()) * R21 * K_inv;
    const Eigen::Vector3d c1_in_2 = f2.T_cw() * c1;
    // No epipole test when kf's centre lies behind kf2.
    const Eigen::Vector2d epipole =
        c1_in_2.z() > 1e-9 ? cam.project(c1_in_2) : Eigen::Vector2d(1e12, 1e12);
    const std::vector<int> candidates1 = unmatched(f1), candidates2 = unmatched(f2);
    const std::vector<cv::KeyPoint> keypoints2 = f2.keypoints();
    const cv::Mat descriptors2 = f2.descriptors();
    if (sharing) sharing->map_lock->unlock();
    const auto matches = search_for_triangulation(keypoints1, descriptors1, candidates1,
                                                  keypoints2, descriptors2, candidates2, F21,
                                                  epipole, search);
    if (sharing) {
      sharing->map_lock->lock();
      // Only a new map removes keyframes meanwhile (the mapper is the one that culls).
      if (map_.keyframe(kf.id()).get() != &kf || map_.keyframe(id) != kf2) return false;
    }
    for (const auto& m : matches) {
      Eigen::Vector3d p_w;
      if (check_new_point(cam, view_of(f1, m.query), view_of(f2, m.train), tparams, &p_w) !=
          PointCheck::kOk) {
        continue;
      }
      auto mp = map_.add_point(p_w, kf, m.query);
      map_.add_observation(mp, *kf2, m.train);
      map_.update_point(*mp);
      recent_points_.push_back(mp);
      ++stats_.triangulated_points;
    }
  }
  if (stats_.triangulated_points > 0) map_.update_covisibility(kf);
  return true;
}

void LocalMapper::replace_point(const std::shared_ptr<MapPoint>& loser,
                                const std::shared_ptr<MapPoint>& winner) {
  if (loser == winner || loser->bad() || winner->bad()) return;
  const std::map<long, int> obs = loser->observations();
  for (const auto& [kf_id, index] : obs) {
    auto k = map_.keyframe(kf_id);
    if (!k) continue;
    if (!winner->observed_by(kf_id)) {
      map_.add_observation(winner, *k, index);
    } else if (k->frame().map_point(index) == loser) {
      k->frame().clear_map_point(index);
    }
  }
  winner->increase_visible(loser->visible());
  winner->increase_found(loser->found());
  map_.erase_point(loser);
  map_.update_point(*winner);
}

void LocalMapper::fuse_into(KeyFrame& target,
                            const std::vector<std::shared_ptr<MapPoint>>& points) {
  const PinholeCamera& cam = config_.camera;
  Frame& f = target.frame();
  const Eigen::Vector3d centre = f.centre();
  const double scale = config_.orb.scale_factor;
  for (const auto& mp : points) {
    if (mp->bad() || mp->observed_by(target.id())) continue;
    const std::optional<PointInView> view = project_map_point(*mp, f.T_cw(), centre, cam);
    if (!view) continue;
    // ORB-SLAM's Fuse bounds the viewing angle by the product, not by view_cos() < 0.5 (the
    // two differ by rounding at the bound).
    if (view->view_dot < 0.5 * view->distance) continue;
    const Eigen::Vector2d& uv = view->uv;
    const int octave = mp->predict_octave(view->distance, scale, config_.orb.n_levels);
    const double radius = 3.0 * std::pow(scale, octave);
    int best = kOrbThLow + 1, best_i = -1;
    for (int i : f.grid().in_radius(uv.x(), uv.y(), radius, std::max(0, octave - 1), octave)) {
      if (!f.is_background(i)) continue;
      const double s2 = std::pow(scale, 2.0 * f.octave(i));
      if ((f.uv(i) - uv).squaredNorm() > kChi2TwoDof * s2) continue;
      const int d = hamming_distance(mp->descriptor(), f.descriptor(i));
      if (d < best) {
        best = d;
        best_i = i;
      }
    }
    if (best_i < 0) continue;
    const auto existing = f.map_point(best_i);
    if (existing && !existing->bad()) {
      if (existing == mp) continue;
      if (existing->num_observations() > mp->num_observations()) {
        replace_point(mp, existing);
      } else {
        replace_point(existing, mp);
      }
    } else {
      map_.add_observation(mp, target, best_i);
      map_.update_point(*mp);
    }
    ++stats_.fused_points;
  }
}

void LocalMapper::search_in_neighbours(KeyFrame& kf) {
  std::vector<std::shared_ptr<KeyFrame>> targets;
  for (long id : kf.best_covisibles(10)) {
    if (auto k = map_.keyframe(id)) targets.push_back(k);
  }
  auto points_of = [](const KeyFrame& k) {
    std::vector<std::shared_ptr<MapPoint>> out;
    const Frame& f = k.frame();
    for (int i = 0; i < f.size(); ++i) {
      const auto& mp = f.map_point(i);
      if (usable(mp)) out.push_back(mp);
    }
    return out;
  };
  // The keyframe's points into its neighbours, then theirs into it (ORB-SLAM's two passes).
  for (const auto& t : targets) fuse_into(*t, points_of(kf));
  std::vector<std::shared_ptr<MapPoint>> theirs;
  std::set<long> seen;
  for (const auto& t : targets) {
    for (const auto& mp : points_of(*t)) {
      if (seen.insert(mp->id()).second) theirs.push_back(mp);
    }
  }
  fuse_into(kf, theirs);
  for (const auto& mp : points_of(kf)) map_.update_point(*mp);
  map_.update_covisibility(kf);
}

void LocalMapper::local_bundle_adjustment(KeyFrame& kf, const MapSharing* sharing) {
  const auto t0 = std::chrono::steady_clock::now();
  const std::optional<LocalBaResult> r =
      motslam::local_bundle_adjustment(config_, map_, objects_, kf, local_window(kf), sharing);
  if (!r) return;
  stats_.aborted_bas = r->aborted ? 1 : 0;
  stats_.discarded = r->discarded ? 1 : 0;
  stats_.local_keyframes = r->local_keyframes;
  stats_.fixed_keyframes = r->fixed_keyframes;
  stats_.dropped_fixed_keyframes = r->dropped_fixed_keyframes;
  stats_.local_points = r->local_points;
  if (!r->solved) return;
  stats_.ba_outliers += r->outliers;
  if (r->object) {
    stats_.object_ba_objects = r->object->objects;
    stats_.object_ba_object_poses = r->object->object_poses;
    stats_.object_ba_points = r->object->points;
    stats_.object_ba_observations = r->object->observations;
    stats_.object_ba_outliers = r->object->outliers;
  }
  stats_.ba_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// ORB-SLAM's KeyFrameCulling over the new keyframe's covisible keyframes (ORB-SLAM2's count:
// a point is redundant when at least 3 other keyframes see it at the same or a finer scale;
// ORB-SLAM3 asks for more than 3). In forward motion it seldom fires, as in ORB-SLAM: a close
// point is seen by few keyframes, and the newer ones see it at a coarser scale, so it cannot
// bound an exploring map: max_keyframes does (docs/experiments.md, Keyframe culling in forward
// motion and the bounded map).
void LocalMapper::cull_keyframes(KeyFrame& kf) {
  const long origin = map_.keyframes().begin()->first;
  const bool depth_points = config_.mode != Mode::kMono;
  for (long id : kf.best_covisibles()) {
    if (id == origin || id == kf.id()) continue;
    auto k = map_.keyframe(id);
    if (!k) continue;
    const Frame& f = k->frame();
    int n_points = 0, n_redundant = 0;
    for (int i = 0; i < f.size(); ++i) {
      const auto& mp = f.map_point(i);
      if (!usable(mp)) continue;
      // With depth, only close points count (ORB-SLAM's stereo rule).
      if (depth_points && (!f.has_depth(i) || f.depth(i) > config_.close_depth)) continue;
      ++n_points;
      if (mp->num_observations() <= 3) continue;
      const int level = f.octave(i);
      int seen = 0;
      for (const auto& [other, index] : mp->observations()) {
        if (other == id) continue;
        auto o = map_.keyframe(other);
        if (o && o->frame().octave(index) <= level + 1 && ++seen >= 3) break;
      }
      if (seen >= 3) ++n_redundant;
    }
    if (n_points > 0 && n_redundant > config_.keyframe_redundancy * n_points) {
      erase_keyframe(k);
      ++stats_.culled_keyframes;
    }
  }
  if (stats_.culled_keyframes > 0) map_.update_covisibility(kf);
}

void LocalMapper::bound_keyframes(KeyFrame& kf) {
  const int bound = config_.max_keyframes;
  if (bound <= 0 || map_.num_keyframes() <= bound) return;
  // The local BA's window stays: kf (the tracker's reference keyframe, made from its last
  // frame, so it holds every point that frame tracks) and its best covisible keyframes.
  const std::map<long, std::shared_ptr<KeyFrame>> window = local_window(kf);
  std::vector<std::shared_ptr<KeyFrame>> oldest;
  const int excess = map_.num_keyframes() - bound;
  for (const auto& [id, k] : map_.keyframes()) {  // id order: the oldest first
    if (static_cast<int>(oldest.size()) >= excess) break;
    if (!window.count(id)) oldest.push_back(k);
  }
  for (const auto& k : oldest) {
    erase_keyframe(k);
    ++stats_.bounded_keyframes;
  }
  if (!oldest.empty()) map_.update_covisibility(kf);
}

std::map<long, std::shared_ptr<KeyFrame>> LocalMapper::local_window(const KeyFrame& kf) const {
  std::map<long, std::shared_ptr<KeyFrame>> window;
  if (auto k = map_.keyframe(kf.id())) window[kf.id()] = k;
  for (long id : kf.best_covisibles(config_.max_local_keyframes_ba - 1)) {
    if (auto k = map_.keyframe(id)) window[id] = k;
  }
  return window;
}

void LocalMapper::erase_keyframe(const std::shared_ptr<KeyFrame>& k) {
  const long id = k->id();
  map_.erase_keyframe(k);
  if (objects_) objects_->erase_keyframe(id);
}

}  // namespace motslam
