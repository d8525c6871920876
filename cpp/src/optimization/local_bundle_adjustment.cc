#include "motslam/optimization/local_bundle_adjustment.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <optional>
#include <set>
#include <utility>
#include <vector>

#include <ceres/cost_function.h>

#include "motslam/geometry/chi_square.h"
#include "motslam/map/map_point.h"
#include "motslam/optimization/bundle_problem.h"
#include "motslam/optimization/depth_reprojection_error.h"
#include "motslam/optimization/reprojection_error.h"
#include "motslam/optimization/se3_manifold.h"

namespace motslam {

namespace {

// ORB-SLAM's Huber thresholds: the 95 % chi-square bounds of 2 and 3 degrees of freedom.
const double kHuberMono = std::sqrt(kChi2TwoDof);
const double kHuberStereo = std::sqrt(kChi2ThreeDof);

// The keypoint's measurement is copied at collect time, so that the solves and the chi-square
// tests never read the map (thread mode runs them without the map lock).
struct Observation {
  long kf_id;
  long point_id;
  int index;
  Eigen::Vector2d uv = Eigen::Vector2d::Zero();
  double depth = 0.0;      // metres, for a stereo observation
  double inv_sigma = 1.0;  // sqrt of the octave's information
  bool stereo = false;     // ORB-SLAM's stereo residual: a depth and a virtual baseline
  double chi2 = 0.0;
  bool valid = true;
  int point_slot = -1;  // the point's place in the point storage
  // Set by bind(): the parameter blocks and the residual.
  double* pose = nullptr;
  double* point = nullptr;
  const ceres::CostFunction* cost = nullptr;  // in LocalBa's cost storage
};

// One local BA: collect() gathers the problem from the map, bind() lays out the parameters,
// then two solve() rounds with classify() after each, and finish() writes the result back.
class LocalBa {
 public:
  LocalBa(const Config& config, Map& map, ObjectMap* objects)
      : config_(config), map_(map), objects_(objects),
        bf_(config.camera.fx() * config.virtual_baseline),
        use_depth_(config.mode != Mode::kMono && bf_ > 0.0) {}

  // The window's points, the fixed second ring, the observations and the gauge; false when
  // nothing is free.
  bool collect(const KeyFrame& kf, const std::map<long, std::shared_ptr<KeyFrame>>& window,
               LocalBaResult& result);
  // Parameters live in two arrays in id order (camera poses, then object poses; background
  // points, then foreground points), as bundle_problem.h takes them: both solvers order the
  // blocks by address, so this keeps the solve independent of the allocator. Each
  // observation gets its blocks and its cost function, which every solve and chi-square test
  // reuses (the problems own none of their cost and loss functions).
  void bind();
  // True when `abort` stopped it.
  bool solve(bool robust, int iterations, const std::atomic<bool>* abort);
  // Marks the observations above their chi-square bound (or failing) as not valid.
  void classify();
  void run(const KeyFrame& kf, LocalBaResult& result, const MapSharing* sharing);

 private:
  double* pose_of(long kf_id) { return &pose_storage_[7 * pose_slot_.at(kf_id)]; }
  // With depth (and a virtual baseline) an observation is ORB-SLAM's stereo residual.
  static bool is_stereo(const Observation& o) { return o.stereo; }
  // The observation's cost function, in the next free slot of the storage collect() sized:
  // called once per observation.
  const ceres::CostFunction* cost_of(const Observation& o);
  // chi2 of a bound observation at the current parameters (infinity when behind the camera).
  static double chi2_of(const Observation& o);

  const Config& config_;
  Map& map_;
  ObjectMap* objects_;
  const double bf_;
  const bool use_depth_;
  std::map<long, std::shared_ptr<KeyFrame>> local_, fixed_;
  std::vector<std::shared_ptr<MapPoint>> points_;  // ascending id
  std::vector<Observation> obs_;
  // The cost functions in two arrays that collect() sizes (they can be neither copied nor
  // moved): one allocation each instead of one per observation.
  std::unique_ptr<std::optional<ReprojectionError>[]> mono_costs_;
  std::unique_ptr<std::optional<DepthReprojectionError>[]> stereo_costs_;
  size_t n_mono_costs_ = 0, n_stereo_costs_ = 0;
  std::set<long> constant_;
  std::unique_ptr<ObjectBundleAdjustment> fg_;
  std::map<long, int> pose_slot_;
  std::vector<double> pose_storage_, point_storage_;
};

bool LocalBa::collect(const KeyFrame& kf, const std::map<long, std::shared_ptr<KeyFrame>>& window,
                      LocalBaResult& result) {
  local_ = window;
  // The window's points in id order, each once (sorting the keyframes' slots is cheaper than
  // an ordered map of shared pointers).
  std::vector<const std::shared_ptr<MapPoint>*> seen;
  for (const auto& [id, k] : local_) {
    const Frame& f = k->frame();
    for (int i = 0; i < f.size(); ++i) {
      if (usable(f.map_point(i))) seen.push_back(&f.map_point(i));
    }
  }
  std::sort(seen.begin(), seen.end(), [](auto* a, auto* b) { return (*a)->id() < (*b)->id(); });
  seen.erase(std::unique(seen.begin(), seen.end(),
                         [](auto* a, auto* b) { return (*a)->id() == (*b)->id(); }),
             seen.end());
  points_.reserve(seen.size());
  for (const auto* mp : seen) points_.push_back(*mp);
  // Every observation of the window's points once, flat: the two passes below read it instead
  // of walking each point's tree twice.
  struct Sighting {
    long kf_id;
    int index, point_slot;
  };
  std::vector<Sighting> sightings;
  for (size_t slot = 0; slot < points_.size(); ++slot) {
    for (const auto& [kf_id, index] : points_[slot]->observations()) {
      sightings.push_back({kf_id, index, static_cast<int>(slot)});
    }
  }
  std::vector<long> local_ids;
  local_ids.reserve(local_.size());
  for (const auto& [id, k] : local_) local_ids.push_back(id);
  auto is_local = [&](long id) {
    return std::binary_search(local_ids.begin(), local_ids.end(), id);
  };
  // Fixed keyframes: the others observing the local points (ORB-SLAM's second ring), at most
  // max_fixed_keyframes_ba of them (< 0: twice the free ones), those seeing most points first
  // (the lower id on ties); observations by the rest are left out.
  std::vector<long> outside;
  for (const Sighting& s : sightings) {
    if (!is_local(s.kf_id) && map_.find_keyframe(s.kf_id)) outside.push_back(s.kf_id);
  }
  std::sort(outside.begin(), outside.end());
  const int max_fixed = config_.max_fixed_keyframes_ba >= 0
                            ? config_.max_fixed_keyframes_ba
                            : 2 * static_cast<int>(local_.size());
  std::vector<std::pair<int, long>> ring;  // (-points seen, id)
  for (size_t k = 0; k < outside.size();) {
    size_t end = k;
    while (end < outside.size() && outside[end] == outside[k]) ++end;
    ring.emplace_back(-static_cast<int>(end - k), outside[k]);
    k = end;
  }
  std::sort(ring.begin(), ring.end());
  for (const auto& [n, id] : ring) {
    if (static_cast<int>(fixed_.size()) >= max_fixed) break;
    fixed_[id] = map_.keyframe(id);
  }
  result.dropped_fixed_keyframes = static_cast<int>(ring.size() - fixed_.size());
  // The window's keyframes, local and fixed, by id.
  std::vector<std::pair<long, const KeyFrame*>> window_frames;
  for (const auto* group : {&local_, &fixed_}) {
    for (const auto& [id, k] : *group) window_frames.emplace_back(id, k.get());
  }
  std::sort(window_frames.begin(), window_frames.end());
  size_t n_stereo = 0;
  for (const Sighting& s : sightings) {
    const auto it = std::lower_bound(window_frames.begin(), window_frames.end(),
                                     std::pair<long, const KeyFrame*>(s.kf_id, nullptr));
    if (it == window_frames.end() || it->first != s.kf_id) continue;
    const Frame& f = it->second->frame();
    Observation& o = obs_.emplace_back();
    o.kf_id = s.kf_id;
    o.point_id = points_[static_cast<size_t>(s.point_slot)]->id();
    o.point_slot = s.point_slot;
    o.index = s.index;
    o.uv = f.uv(s.index);
    o.inv_sigma = std::sqrt(f.inv_sigma2(s.index));
    o.stereo = use_depth_ && f.has_depth(s.index);
    if (o.stereo) {
      o.depth = f.depth(s.index);
      ++n_stereo;
    }
  }
  mono_costs_ = std::make_unique<std::optional<ReprojectionError>[]>(obs_.size() - n_stereo);
  stereo_costs_ = std::make_unique<std::optional<DepthReprojectionError>[]>(n_stereo);
  // Gauge: the map's first keyframe stays put; without it or any fixed keyframe, the oldest
  // local one does.
  const long origin = map_.keyframes().begin()->first;
  for (const auto& [id, k] : fixed_) constant_.insert(id);
  if (local_.count(origin)) constant_.insert(origin);
  if (constant_.empty()) constant_.insert(local_.begin()->first);
  result.local_keyframes = static_cast<int>(local_.size());
  result.fixed_keyframes = static_cast<int>(constant_.size());
  result.local_points = static_cast<int>(points_.size());
  const bool cameras_free =
      static_cast<int>(constant_.size()) < static_cast<int>(local_.size() + fixed_.size());

  // The object local BA's foreground part (kMotslam with an object map): F', the objects'
  // keyframe poses and points. Camera poses it needs outside the window are constant.
  if (objects_ && config_.mode == Mode::kMotslam && config_.object_ba) {
    fg_ = std::make_unique<ObjectBundleAdjustment>(config_, map_, *objects_);
    fg_->collect(kf);
    if (fg_->empty()) fg_.reset();
  }
  return cameras_free || fg_;
}

void LocalBa::bind() {
  for (const auto* group : {&local_, &fixed_}) {
    for (const auto& [id, k] : *group) pose_slot_[id] = 0;
  }
  if (fg_) {
    for (long id : fg_->camera_keyframes()) {
      if (pose_slot_.count(id)) continue;
      pose_slot_[id] = 0;
      constant_.insert(id);
    }
  }
  const size_t n_cameras = pose_slot_.size();
  pose_storage_.resize(7 * (n_cameras + (fg_ ? fg_->num_pose_blocks() : 0)));
  point_storage_.resize(3 * (points_.size() + (fg_ ? fg_->num_point_blocks() : 0)));
  int k = 0;
  for (auto& [id, slot] : pose_slot_) {
    slot = k++;
    SE3Manifold::to_params(map_.keyframe(id)->T_cw(), &pose_storage_[7 * slot]);
  }
  k = 0;
  for (const auto& mp : points_) {
    Eigen::Map<Eigen::Vector3d> p(&point_storage_[3 * k]);
    p = mp->p_w();
    ++k;
  }
  for (auto& o : obs_) {
    o.pose = pose_of(o.kf_id);
    o.point = &point_storage_[3 * o.point_slot];
    o.cost = cost_of(o);
  }
  if (fg_) {
    fg_->bind(&pose_storage_[7 * n_cameras], &point_storage_[3 * points_.size()],
              [this](long kf_id) { return pose_of(kf_id); });
  }
}

const ceres::CostFunction* LocalBa::cost_of(const Observation& o) {
  if (o.stereo) {
    return &stereo_costs_[n_stereo_costs_++].emplace(config_.camera, o.uv, o.depth, bf_,
                                                     o.inv_sigma);
  }
  return &mono_costs_[n_mono_costs_++].emplace(config_.camera, o.uv, o.inv_sigma);
}

double LocalBa::chi2_of(const Observation& o) {
  const double* params[2] = {o.pose, o.point};
  double r[3] = {0.0, 0.0, 0.0};
  if (!o.cost->Evaluate(params, r, nullptr)) return std::numeric_limits<double>::infinity();
  return r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
}

bool LocalBa::solve(bool robust, int iterations, const std::atomic<bool>* abort) {
  if (iterations <= 0) return false;  // ba_iterations_refine 0: ORB-SLAM3's single round
  const int n_poses = static_cast<int>(pose_storage_.size() / 7);
  const int n_points = static_cast<int>(point_storage_.size() / 3);
  const std::unique_ptr<BundleProblem> problem =
      config_.ba_use_ceres
          ? make_ceres_bundle_problem(pose_storage_.data(), n_poses, point_storage_.data(), n_points)
          : make_schur_bundle_problem(pose_storage_.data(), n_poses, point_storage_.data(),
                                      n_points);
  for (long id : constant_) problem->set_constant(pose_of(id));
  for (const auto& o : obs_) {
    if (!o.valid) continue;
    const double huber = !robust ? 0.0 : is_stereo(o) ? kHuberStereo : kHuberMono;
    problem->add_residual(o.cost, huber, {o.pose, o.point});
  }
  if (fg_) fg_->add_residuals(*problem, robust ? kHuberMono : 0.0);
  if (problem->num_residuals() == 0) return false;
  BundleSolveOptions options;
  options.max_iterations = iterations;
  options.function_tolerance = config_.ba_function_tolerance;
  options.threads = config_.ba_threads;
  options.abort = abort;
  return problem->solve(options).aborted;
}

void LocalBa::classify() {
  for (auto& o : obs_) {
    o.chi2 = chi2_of(o);
    if (!(o.chi2 <= (is_stereo(o) ? kChi2ThreeDof : kChi2TwoDof))) o.valid = false;
  }
}

void LocalBa::run(const KeyFrame& kf, LocalBaResult& result, const MapSharing* sharing) {
  bind();
  // Observations already failing (a point behind a camera) would stop the solver's first step
  // (ObjectBundleAdjustment::bind did the same for the foreground ones).
  for (auto& o : obs_) o.valid = std::isfinite(chi2_of(o));
  const std::atomic<bool>* abort = sharing ? sharing->abort : nullptr;
  std::unique_lock<std::mutex>* lock = sharing ? sharing->map_lock : nullptr;
  if (lock) lock->unlock();
  // From here to the lock below only the copies are read (Observation, the storages).
  result.aborted = solve(true, config_.ba_iterations_robust, abort);
  classify();
  if (fg_) fg_->classify(false);
  // ORB-SLAM skips its second round when the BA was stopped, or a keyframe waits.
  if (!result.aborted && !(abort && abort->load())) {
    result.aborted = solve(false, config_.ba_iterations_refine, abort);
  } else {
    result.aborted = true;
  }
  for (auto& o : obs_) o.valid = true;
  classify();
  if (fg_) fg_->classify(true);
  if (lock) {
    lock->lock();
    // The tracking thread adds keyframes and points meanwhile, and erases nothing, unless it
    // started a new map (Map::reset): then the result belongs to no map any more.
    if (map_.keyframe(kf.id()).get() != &kf) {
      result.discarded = true;
      return;
    }
  }

  // Write back, then drop the observations that stayed outliers.
  for (const auto& [id, k] : local_) {
    if (!constant_.count(id)) k->set_T_cw(SE3Manifold::from_params(pose_of(id)));
  }
  int point_slot = 0;
  for (const auto& mp : points_) {
    if (!mp->bad()) mp->set_p_w(Eigen::Map<const Eigen::Vector3d>(&point_storage_[3 * point_slot]));
    ++point_slot;
  }
  for (const auto& o : obs_) {
    if (o.valid) continue;
    auto mp = map_.point(o.point_id);
    if (usable(mp)) {
      map_.erase_observation(mp, o.kf_id);
      ++result.outliers;
    }
  }
  // erase_observation refreshed the descriptors of the points it touched; the others' stay.
  for (const auto& mp : points_) map_.update_view(*mp);
  result.solved = true;
  if (fg_) {
    fg_->finish();
    result.object = fg_->stats();
  }
}

}  // namespace

std::optional<LocalBaResult> local_bundle_adjustment(
    const Config& config, Map& map, ObjectMap* objects, const KeyFrame& kf,
    const std::map<long, std::shared_ptr<KeyFrame>>& window, const MapSharing* sharing) {
  if (!window.count(kf.id())) return std::nullopt;
  LocalBaResult result;
  LocalBa ba(config, map, objects);
  if (ba.collect(kf, window, result)) ba.run(kf, result, sharing);
  return result;
}

}  // namespace motslam
