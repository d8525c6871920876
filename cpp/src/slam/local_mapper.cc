#include "motslam/slam/local_mapper.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <stdexcept>
#include <string>
#include <utility>

#include <Eigen/LU>
#include <ceres/ceres.h>

#include "motslam/optimization/cost_functions.h"
#include "motslam/optimization/depth_reprojection_error.h"
#include "motslam/map/map_point.h"
#include "motslam/optimization/object_bundle_adjustment.h"
#include "motslam/features/orb_matcher.h"
#include "motslam/optimization/reprojection_error.h"
#include "motslam/optimization/se3_manifold.h"
#include "motslam/geometry/chi_square.h"
#include "motslam/geometry/so3.h"
#include "motslam/geometry/triangulation.h"
#include "motslam/slam/projection_search.h"

namespace motslam {

LocalMapper::LocalMapper(const Config& config, Map& map, ObjectMap* objects)
    : config_(config), map_(map), objects_(objects) {
  if (config.max_keyframes != 0 &&
      (config.max_keyframes < 0 || config.max_keyframes < config.max_local_keyframes_ba)) {
    throw std::invalid_argument(
        "max_keyframes: expected 0 (unlimited) or an integer >= max_local_keyframes_ba (" +
        std::to_string(config.max_local_keyframes_ba) + "), got " +
        std::to_string(config.max_keyframes));
  }
}

void LocalMapper::process(const std::shared_ptr<KeyFrame>& kf) {
  stats_ = LocalMappingStats();
  process_new_keyframe(*kf);
  cull_recent_points(*kf);
  if (config_.mode != Mode::kRgbd) create_new_points(*kf);
  if (config_.fuse_points) search_in_neighbours(*kf);
  local_bundle_adjustment(*kf);
  cull_keyframes(*kf);
  bound_keyframes(*kf);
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

namespace {

// Median camera-frame depth of the keyframe's points (-1 when it has none).
double median_depth(const KeyFrame& kf) {
  std::vector<double> z;
  const Frame& f = kf.frame();
  for (int i = 0; i < f.size(); ++i) {
    const auto& mp = f.map_point(i);
    if (mp && !mp->bad()) z.push_back((kf.T_cw() * mp->p_w()).z());
  }
  if (z.empty()) return -1.0;
  std::nth_element(z.begin(), z.begin() + z.size() / 2, z.end());
  return z[z.size() / 2];
}

}  // namespace

void LocalMapper::create_new_points(KeyFrame& kf) {
  const bool mono = config_.mode == Mode::kMono;
  const PinholeCamera& cam = config_.camera;
  const Eigen::Matrix3d K = cam.K();
  const Eigen::Matrix3d K_inv = K.inverse();
  const double scale_factor = config_.orb.scale_factor;
  const Frame& f1 = kf.frame();
  const Eigen::Vector3d c1 = f1.centre();
  TriangulationSearchParams search;
  search.scale_factor = scale_factor;
  TriangulationParams tparams;
  tparams.ratio_factor = kScaleConsistencySlack * scale_factor;
  auto unmatched = [](const Frame& f) {
    std::vector<int> out;
    for (int i = 0; i < f.size(); ++i) {
      const auto& mp = f.map_point(i);
      if ((!mp || mp->bad()) && f.is_background(i)) out.push_back(i);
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
      const double median = median_depth(*kf2);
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
    const auto matches =
        search_for_triangulation(f1.keypoints(), f1.descriptors(), unmatched(f1), f2.keypoints(),
                                 f2.descriptors(), unmatched(f2), F21, epipole, search);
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

void LocalMapper::fuse_into(KeyFrame& target, const std::vector<std::shared_ptr<MapPoint>>& points) {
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
      if (mp && !mp->bad()) out.push_back(mp);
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

namespace {

struct Observation {
  long kf_id;
  long point_id;
  int index;
  double chi2 = 0.0;
  bool valid = true;
};

}  // namespace

void LocalMapper::local_bundle_adjustment(KeyFrame& kf) {
  const auto t0 = std::chrono::steady_clock::now();
  std::map<long, std::shared_ptr<KeyFrame>> local = local_window(kf);
  if (!local.count(kf.id())) return;  // kf is not in the map: nothing to refine about it
  std::map<long, std::shared_ptr<MapPoint>> points;
  for (const auto& [id, k] : local) {
    const Frame& f = k->frame();
    for (int i = 0; i < f.size(); ++i) {
      const auto& mp = f.map_point(i);
      if (mp && !mp->bad()) points[mp->id()] = mp;
    }
  }
  // Fixed keyframes: the others observing the local points (ORB-SLAM's second ring), at most
  // max_fixed_keyframes_ba of them (< 0: twice the free ones), those seeing most points first
  // (the lower id on ties); observations by the rest are left out.
  std::map<long, int> seen_by;
  for (const auto& [pid, mp] : points) {
    for (const auto& [kf_id, index] : mp->observations()) {
      if (!local.count(kf_id) && map_.keyframe(kf_id)) ++seen_by[kf_id];
    }
  }
  const int max_fixed = config_.max_fixed_keyframes_ba >= 0
                            ? config_.max_fixed_keyframes_ba
                            : 2 * static_cast<int>(local.size());
  std::vector<std::pair<int, long>> ring;
  for (const auto& [id, n] : seen_by) ring.emplace_back(-n, id);
  std::sort(ring.begin(), ring.end());
  std::map<long, std::shared_ptr<KeyFrame>> fixed;
  for (const auto& [n, id] : ring) {
    if (static_cast<int>(fixed.size()) >= max_fixed) break;
    fixed[id] = map_.keyframe(id);
  }
  stats_.dropped_fixed_keyframes = static_cast<int>(ring.size() - fixed.size());
  std::vector<Observation> obs;
  for (const auto& [pid, mp] : points) {
    for (const auto& [kf_id, index] : mp->observations()) {
      if (!local.count(kf_id) && !fixed.count(kf_id)) continue;
      obs.push_back({kf_id, pid, index});
    }
  }
  // Gauge: the map's first keyframe stays put; without it or any fixed keyframe, the oldest
  // local one does.
  const long origin = map_.keyframes().begin()->first;
  std::set<long> constant;
  for (const auto& [id, k] : fixed) constant.insert(id);
  if (local.count(origin)) constant.insert(origin);
  if (constant.empty()) constant.insert(local.begin()->first);
  stats_.local_keyframes = static_cast<int>(local.size());
  stats_.fixed_keyframes = static_cast<int>(constant.size());
  stats_.local_points = static_cast<int>(points.size());
  const bool cameras_free =
      static_cast<int>(constant.size()) < static_cast<int>(local.size() + fixed.size());

  // The object local BA's foreground part (kMotslam with an object map): F', the objects'
  // keyframe poses and points. Camera poses it needs outside the window are constant.
  std::unique_ptr<ObjectBundleAdjustment> fg;
  if (objects_ && config_.mode == Mode::kMotslam && config_.object_ba) {
    fg = std::make_unique<ObjectBundleAdjustment>(config_, map_, *objects_);
    fg->collect(kf);
    if (fg->empty()) fg.reset();
  }
  if (!cameras_free && !fg) return;

  // Parameters live in two arrays in id order (camera poses, then object poses; background
  // points, then foreground points): Ceres orders the blocks of an elimination group by
  // address, so this keeps the solve independent of where the allocator puts them.
  std::map<long, int> pose_slot, point_slot;
  for (const auto* group : {&local, &fixed}) {
    for (const auto& [id, k] : *group) pose_slot[id] = 0;
  }
  if (fg) {
    for (long id : fg->camera_keyframes()) {
      if (pose_slot.count(id)) continue;
      pose_slot[id] = 0;
      constant.insert(id);
    }
  }
  const size_t n_cameras = pose_slot.size();
  std::vector<double> pose_storage(7 * (n_cameras + (fg ? fg->num_pose_blocks() : 0)));
  std::vector<double> point_storage(3 * (points.size() + (fg ? fg->num_point_blocks() : 0)));
  {
    int k = 0;
    for (auto& [id, slot] : pose_slot) {
      slot = k++;
      SE3Manifold::to_params(map_.keyframe(id)->T_cw(), &pose_storage[7 * slot]);
    }
    k = 0;
    for (const auto& [pid, mp] : points) {
      point_slot[pid] = k;
      Eigen::Map<Eigen::Vector3d> p(&point_storage[3 * k]);
      p = mp->p_w();
      ++k;
    }
  }
  auto pose_of = [&](long kf_id) { return &pose_storage[7 * pose_slot.at(kf_id)]; };
  auto point_of = [&](long pid) { return &point_storage[3 * point_slot.at(pid)]; };
  if (fg) fg->bind(&pose_storage[7 * n_cameras], &point_storage[3 * points.size()], pose_of);

  // With depth (and a virtual baseline) an observation is ORB-SLAM's stereo residual.
  const double bf = config_.camera.fx() * config_.virtual_baseline;
  const bool use_depth = config_.mode != Mode::kMono && bf > 0.0;
  auto cost_of = [&](const Observation& o) -> ceres::CostFunction* {
    const Frame& f = map_.keyframe(o.kf_id)->frame();
    const double inv_sigma = std::sqrt(f.inv_sigma2(o.index));
    if (use_depth && f.has_depth(o.index)) {
      return DepthReprojectionError::Create(config_.camera, f.uv(o.index), f.depth(o.index), bf,
                                            inv_sigma);
    }
    return ReprojectionError::Create(config_.camera, f.uv(o.index), inv_sigma);
  };
  auto is_stereo = [&](const Observation& o) {
    return use_depth && map_.keyframe(o.kf_id)->frame().has_depth(o.index);
  };
  // chi2 of an observation at the current parameters (infinity when behind the camera).
  auto chi2_of = [&](const Observation& o) {
    std::unique_ptr<ceres::CostFunction> cost(cost_of(o));
    const double* params[2] = {pose_of(o.kf_id), point_of(o.point_id)};
    double r[3] = {0.0, 0.0, 0.0};
    if (!cost->Evaluate(params, r, nullptr)) return std::numeric_limits<double>::infinity();
    return r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
  };

  auto solve = [&](bool robust, int iterations) {
    ceres::Problem::Options popts;
    popts.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    ceres::Problem problem(popts);
    SE3Manifold manifold;
    auto ordering = std::make_shared<ceres::ParameterBlockOrdering>();
    std::set<long> used_points, used_poses;
    for (const auto& o : obs) {
      if (!o.valid) continue;
      ceres::LossFunction* loss = nullptr;
      if (robust) {
        loss = new ceres::HuberLoss(std::sqrt(is_stereo(o) ? kChi2ThreeDof : kChi2TwoDof));
      }
      double* pose = pose_of(o.kf_id);
      double* point = point_of(o.point_id);
      problem.AddResidualBlock(cost_of(o), loss, pose, point);
      if (used_poses.insert(o.kf_id).second) {
        problem.SetManifold(pose, &manifold);
        if (constant.count(o.kf_id)) problem.SetParameterBlockConstant(pose);
        ordering->AddElementToGroup(pose, 1);
      }
      if (used_points.insert(o.point_id).second) ordering->AddElementToGroup(point, 0);
    }
    if (fg) {
      fg->add_residuals(problem, &manifold, *ordering, robust);
      for (long id : fg->camera_keyframes()) {
        double* pose = pose_of(id);
        if (!used_poses.insert(id).second || !problem.HasParameterBlock(pose)) continue;
        problem.SetManifold(pose, &manifold);
        if (constant.count(id)) problem.SetParameterBlockConstant(pose);
        ordering->AddElementToGroup(pose, 1);
      }
    }
    if (problem.NumResidualBlocks() == 0) return;
    ceres::Solver::Options options;
    options.linear_solver_type = ceres::DENSE_SCHUR;
    options.linear_solver_ordering = ordering;
    options.max_num_iterations = iterations;
    options.num_threads = 1;
    options.logging_type = ceres::SILENT;
    options.minimizer_progress_to_stdout = false;
    ceres::Solver::Summary summary;
    ceres::Solve(options, &problem, &summary);
  };

  auto classify = [&]() {
    for (auto& o : obs) {
      o.chi2 = chi2_of(o);
      if (!(o.chi2 <= (is_stereo(o) ? kChi2ThreeDof : kChi2TwoDof))) o.valid = false;
    }
  };

  // Observations already failing (a point behind a camera) would stop Ceres' first step
  // (ObjectBundleAdjustment::bind did the same for the foreground ones).
  for (auto& o : obs) o.valid = std::isfinite(chi2_of(o));
  solve(true, config_.ba_iterations_robust);
  classify();
  if (fg) fg->classify(false);
  solve(false, config_.ba_iterations_refine);
  for (auto& o : obs) o.valid = true;
  classify();
  if (fg) fg->classify(true);

  // Write back, then drop the observations that stayed outliers.
  for (const auto& [id, k] : local) {
    if (!constant.count(id)) k->set_T_cw(SE3Manifold::from_params(pose_of(id)));
  }
  for (const auto& [pid, mp] : points) {
    mp->set_p_w(Eigen::Map<const Eigen::Vector3d>(point_of(pid)));
  }
  for (const auto& o : obs) {
    if (o.valid) continue;
    auto mp = map_.point(o.point_id);
    if (mp && !mp->bad()) {
      map_.erase_observation(mp, o.kf_id);
      ++stats_.ba_outliers;
    }
  }
  for (const auto& [pid, mp] : points) {
    if (!mp->bad()) map_.update_point(*mp);
  }
  if (fg) {
    fg->finish();
    const ObjectBaStats& s = fg->stats();
    stats_.object_ba_objects = s.objects;
    stats_.object_ba_object_poses = s.object_poses;
    stats_.object_ba_points = s.points;
    stats_.object_ba_observations = s.observations;
    stats_.object_ba_outliers = s.outliers;
  }
  stats_.ba_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// ORB-SLAM's KeyFrameCulling over the new keyframe's covisible keyframes (ORB-SLAM2's count:
// a point is redundant when at least 3 other keyframes see it at the same or a finer scale;
// ORB-SLAM3 asks for more than 3). In forward motion it seldom fires, as in ORB-SLAM: a close
// point is seen by few keyframes, and the newer ones see it at a coarser scale (urban, 60
// frames at 1242x375: 17 % of a candidate's close points redundant on average, 52 % at most;
// with fuse_points 22 % and 62 %), so it cannot bound an exploring map: max_keyframes does.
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
      if (!mp || mp->bad()) continue;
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
