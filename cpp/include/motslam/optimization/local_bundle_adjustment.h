#pragma once

// The local bundle adjustment on the keyframes (ORB-SLAM's Optimizer::LocalBundleAdjustment),
// in Ceres: a window of free keyframes, the points they see, and the other keyframes observing
// those points held fixed (at most Config::max_fixed_keyframes_ba of them), with the map's first
// keyframe as the gauge. Two rounds: Huber loss, then without it and without the observations
// found outliers (chi2 above kChi2TwoDof, kChi2ThreeDof with a depth); the observations still
// outliers after the second round are erased from the map. With an object map in kMotslam mode
// and Config::object_ba, the same problem holds the object part (object_bundle_adjustment.h).

#include <map>
#include <memory>
#include <optional>

#include "motslam/config.h"
#include "motslam/map/keyframe.h"
#include "motslam/map/map.h"
#include "motslam/map/object_map.h"
#include "motslam/optimization/object_bundle_adjustment.h"

namespace motslam {

/// What one local bundle adjustment did (LocalMapper copies it into LocalMappingStats).
struct LocalBaResult {
  int local_keyframes = 0;          ///< keyframes of the window
  int fixed_keyframes = 0;          ///< keyframes held constant (the second ring and the gauge)
  int dropped_fixed_keyframes = 0;  ///< second-ring keyframes left out by the cap
  int local_points = 0;             ///< points optimised
  bool solved = false;  ///< false when nothing was free (every camera constant, no object part)
  int outliers = 0;     ///< background observations erased after the BA
  std::optional<ObjectBaStats> object;  ///< the object part, when it ran
};

/// Refines `window` (kf and its best covisible keyframes, by id) and its points in place, with
/// `objects` (may be null) as the header says. Nothing happens, and nothing is returned, when
/// kf is not in the window.
std::optional<LocalBaResult> local_bundle_adjustment(
    const Config& config, Map& map, ObjectMap* objects, const KeyFrame& kf,
    const std::map<long, std::shared_ptr<KeyFrame>>& window);

}  // namespace motslam
