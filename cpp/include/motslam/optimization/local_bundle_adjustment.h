#pragma once

// The local bundle adjustment on the keyframes (ORB-SLAM's Optimizer::LocalBundleAdjustment),
// (bundle_problem.h): a window of free keyframes, the points they see, and the other keyframes observing
// those points held fixed (at most Config::max_fixed_keyframes_ba of them), with the map's first
// keyframe as the gauge. Two rounds: Huber loss, then without it and without the observations
// found outliers (chi2 above kChi2TwoDof, kChi2ThreeDof with a depth); the observations still
// outliers after the second round are erased from the map. With an object map in kMotslam mode
// and Config::object_ba, the same problem holds the object part (object_bundle_adjustment.h).

#include <atomic>
#include <map>
#include <memory>
#include <mutex>
#include <optional>

#include "motslam/config.h"
#include "motslam/map/keyframe.h"
#include "motslam/map/map.h"
#include "motslam/map/object_map.h"
#include "motslam/optimization/object_bundle_adjustment.h"

namespace motslam {

/// Config.mapping "thread" (slam/mapping_thread.h): how a local BA shares the map with the
/// tracking thread. The problem is collected and bound under the map lock; the solves and
/// the chi-square tests between them read only the BA's own copies (poses, points and each
/// observation's keypoint), so the lock is released for them and taken again to write back.
struct MapSharing {
  std::unique_lock<std::mutex>* map_lock = nullptr;  ///< the map lock, held by the caller
  /// Set by a newer keyframe (ORB-SLAM's mbAbortBA): the solve stops after its iteration.
  const std::atomic<bool>* abort = nullptr;
  /// Keyframes waiting for the mapper (LocalMapper::process reads it; the BA does not).
  const std::atomic<int>* queued = nullptr;
};

/// What one local bundle adjustment did (LocalMapper copies it into LocalMappingStats).
struct LocalBaResult {
  int local_keyframes = 0;          ///< keyframes of the window
  int fixed_keyframes = 0;          ///< keyframes held constant (the second ring and the gauge)
  int dropped_fixed_keyframes = 0;  ///< second-ring keyframes left out by the cap
  int local_points = 0;             ///< points optimised
  bool solved = false;  ///< false when nothing was free (every camera constant, no object part)
  int outliers = 0;     ///< background observations erased after the BA
  /// Thread mode: a newer keyframe stopped the first round (its result is kept, as
  /// ORB-SLAM's) and the second round was skipped.
  bool aborted = false;
  /// Thread mode: the keyframe left the map (a new map) during the solve; nothing written.
  bool discarded = false;
  std::optional<ObjectBaStats> object;  ///< the object part, when it ran
};

/// Refines `window` (kf and its best covisible keyframes, by id) and its points in place, with
/// `objects` (may be null) as the header says. Nothing happens, and nothing is returned, when
/// kf is not in the window. With `sharing` (thread mode) the solves run without the map lock.
std::optional<LocalBaResult> local_bundle_adjustment(
    const Config& config, Map& map, ObjectMap* objects, const KeyFrame& kf,
    const std::map<long, std::shared_ptr<KeyFrame>>& window,
    const MapSharing* sharing = nullptr);

}  // namespace motslam
