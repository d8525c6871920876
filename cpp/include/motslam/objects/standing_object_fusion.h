#pragma once
// The reported centre of a standing object (a parked car) that is posed from its 3D detection
// alone. Far cars have too few smooth keypoints for a pose from points, so their reported box is
// the frame's monocular detection, whose centre is off by about 5 % of the range along the ray.
// A car that stands still is the same point in every frame: all its detections so far, fused by
// their uncertainties in the world frame, place it better than the last one, and rays seen from
// a moving camera at changing angles cross where it stands.
//
// Each detection's covariance is anisotropic about its ray (as fuse_detection_centre's), plus an
// isotropic term for the camera's drift since it was taken: drift_ratio times the distance the
// camera has moved since, because a monocular trajectory's scale error turns into a world-frame
// offset between old and new detections. The history restarts when a new detection disagrees
// with the fused centre of the earlier ones beyond the gate (the car started moving, or the
// track jumped to another car). The centre is reported fused only while the history's
// least-squares speed is below max_speed.
//
// On held-out seeds it lifts the system's pooled AP_bv and AP_3D by several points, to above the
// raw detections'; the gate, the speed bound and the information weighting each measured better
// than their alternatives (docs/experiments.md, Standing-object fusion).
#include <cstddef>
#include <deque>
#include <map>
#include <optional>
#include <set>

#include <Eigen/Core>

namespace motslam {

class ArchiveReader;
class ArchiveWriter;

/// A 3D detection's centre error across its ray, as a fraction of the one along it, and the
/// least sd (m) in each direction: fitted on the oracle inputs (docs/experiments.md, Output
/// fusion: how far to trust points and detections).
inline constexpr double kDetectionLateralRatio = 0.2;
inline constexpr double kMinDetectionSigma = 0.05;

/// The sd (m) of a 3D detection's centre along its viewing ray and across it at `range`:
/// depth_sigma * range, and lateral_ratio of that across, each at least min_sigma. Shared by
/// the single-frame output fusion (fuse_detection_centre) and StandingObjectFusion.
struct DetectionCentreSigmas {
  double along;
  double across;
};
DetectionCentreSigmas detection_centre_sigmas(double range, double depth_sigma,
                                              double lateral_ratio, double min_sigma);

struct StandingObjectFusionOptions {
  /// sd of a detection's centre along its ray, as a fraction of the range
  /// (Config::object_detection_depth_sigma); across the ray lateral_ratio of it.
  double depth_sigma = 0.05;
  double lateral_ratio = kDetectionLateralRatio;
  double min_sigma = kMinDetectionSigma;  ///< m: the least sd of a detection's centre
  double drift_ratio = 0.2;     ///< m of camera drift per metre the camera moved since
  double max_speed = 4.0;       ///< m/s: fused only below (<= 0: never)
  double min_span = 0.5;        ///< s: detections must span this long
  int min_samples = 3;          ///< detections needed
  double gate = 11.34;          ///< squared Mahalanobis distance: chi-square, 3 dof, 99 %
  int max_samples = 100;        ///< the oldest detections are forgotten beyond this
};

class StandingObjectFusion {
 public:
  explicit StandingObjectFusion(
      const StandingObjectFusionOptions& options = StandingObjectFusionOptions())
      : options_(options) {}

  /// One detected centre of object `track_id` (world frame) seen from camera centre camera_w at
  /// time t. A time not after the object's last one is ignored; a centre outside the gate of
  /// the earlier ones' fusion restarts the object's history from it.
  void add(int track_id, double t, const Eigen::Vector3d& centre_w,
           const Eigen::Vector3d& camera_w);
  /// The fused centre of the object's detections seen from camera_w (the drift term grows with
  /// the distance from each detection's camera to it), when the object has at least
  /// min_samples detections spanning min_span seconds whose least-squares speed is below
  /// max_speed; none otherwise.
  std::optional<Eigen::Vector3d> fused_centre(int track_id,
                                              const Eigen::Vector3d& camera_w) const;
  /// Least-squares speed (m/s) of the object's detected centres; none with fewer than two
  /// detections or a zero time span.
  std::optional<double> speed(int track_id) const;
  /// Forgets every object not in `live` (erased tracks).
  void retain(const std::set<int>& live);
  void clear() { history_.clear(); }
  const StandingObjectFusionOptions& options() const { return options_; }

  /// Archive (io/system_archive.h): the detections, not the options.
  void save(ArchiveWriter& w) const;
  void load(ArchiveReader& r);

 private:
  struct Sample {
    double t;
    Eigen::Vector3d centre;
    Eigen::Vector3d camera;

    static constexpr std::size_t kBytes = 7 * 8;  // in a file
    void save(ArchiveWriter& w) const;
    static Sample load(ArchiveReader& r);
  };
  /// The information-weighted mean of `samples` seen from camera_w and its information matrix.
  std::pair<Eigen::Vector3d, Eigen::Matrix3d> fuse(const std::deque<Sample>& samples,
                                                   const Eigen::Vector3d& camera_w) const;
  /// A detection's covariance: about its ray, plus the drift since it was taken.
  Eigen::Matrix3d covariance(const Sample& s, const Eigen::Vector3d& camera_w) const;

  StandingObjectFusionOptions options_;
  std::map<int, std::deque<Sample>> history_;
};

}  // namespace motslam
