#pragma once

// The foreground part of the object local bundle adjustment (the paper's section "Object local
// bundle adjustment", docs/design.md section 1 idea 4), run by LocalMapper inside the same Ceres
// problem as the background part:
//
//   e_fg = sum over t in F' of rho(|z - pi(K T_cw^t T_wo^t p_o)|^2_Sigma)
//
// F' is the keyframe kf with its object co-visible keyframes (ObjectMap::object_covisibles).
// Objects with fewer than two such poses, or without a point seen twice in them, stay out.
// For each object kf observes, its newest Config::object_ba_max_keyframes (at least 2)
// keyframes of F' where it has a pose (ObjectState::keyframe_poses) are kept; their T_wo blocks are free, and so are
// its points (p_o) with two or more observations in those keyframes. Camera poses of F'
// keyframes outside the background window are constant blocks (the mapper owns the camera
// blocks). Huber loss and chi2 threshold 5.991 as e_bg, information by the keypoint's octave.
//
// Gauge: an object's frame can slide, T_wo -> T_wo G with p_o -> G^-1 p_o, leaving e_fg
// unchanged. During the solve the object's oldest pose in the problem is held: its pose
// relative to that keyframe's camera, T_co = T_cw T_wo, is a constant block (so e_fg, which
// only sees T_cw T_wo at each keyframe, never pulls a free camera pose; T_wo is read back as
// T_cw^-1 T_co after the solve). After
// it, the gauge is chosen to agree with the 3D detections: over the object's keyframes that
// have both a pose and a detection, G = mean of D_k = T_wo_k^-1 T_det_k (translation: the
// arithmetic mean; rotation: the chordal mean restricted to a yaw about the object's y axis,
// which is the box's vertical, so an upright object stays upright), then every keyframe pose
// of the object and its current pose become T_wo G, its points G^-1 p_o and its body-frame
// velocity Ad(G^-1) v. This is a choice of gauge, not a prior: e_fg does not change.
//
// Ablations (Config, off by default): object_ba_detection_prior adds SE3PriorError(T_det, S)
// on each free object pose with a detection (the prior then fixes the gauge: no pose is held
// and the gauge step is skipped, except for an object without a detection in the problem);
// object_ba_smoothness_prior adds ConstantVelocityError over each three consecutive keyframe
// poses of an object in the problem (consecutive keyframes, whatever their time spacing), but
// for the triple that starts at the held pose (a T_co block, not a T_wo one).
//
// e_fg is monocular, so an object's scale (its points and its distances to the cameras,
// together) is a null direction of the problem even with the held pose; Levenberg-Marquardt
// leaves it near its start, the scale of the depth-lifted points. The gauge step therefore also
// picks the scale that best agrees with the detections (object_similarity_gauge).

#include <functional>
#include <map>
#include <memory>
#include <vector>

#include <ceres/cost_function.h>

#include "motslam/config.h"
#include "motslam/map/keyframe.h"
#include "motslam/map/map.h"
#include "motslam/map/object_map.h"
#include "motslam/geometry/se3.h"
#include "motslam/optimization/bundle_problem.h"

namespace motslam {

/// What ObjectBundleAdjustment did (copied into LocalMappingStats).
struct ObjectBaStats {
  int objects = 0;       ///< objects in the problem
  int object_poses = 0;  ///< object keyframe pose blocks (the held ones included)
  int points = 0;        ///< foreground point blocks
  int observations = 0;  ///< e_fg residuals
  int outliers = 0;      ///< observations erased after the BA
};

/// The gauge G = mean of T_wo_k^-1 T_det_k over the keyframes present in both maps, as the
/// header comment says (yaw about the object's y axis, mean translation); identity when no
/// keyframe has both.
SE3 object_detection_gauge(const std::map<long, SE3>& keyframe_poses,
                           const std::map<long, SE3>& keyframe_detections);

/// Applies the gauge G to `object`: keyframe poses and the current pose T_wo -> T_wo G, points
/// p_o -> G^-1 p_o, velocity v -> Ad(G^-1) v.
void apply_object_gauge(ObjectState& object, const SE3& G);

/// The similarity gauge: besides sliding, an object's frame can be scaled about each keyframe's
/// camera, as e_fg is monocular: every camera-frame point x_c = T_co_k p_o -> s x_c leaves every
/// projection unchanged. The scale left by the solve is that of the depth map at the keyframes
/// where the points were lifted (a few per cent off, the same for many frames); the detections
/// of all the object's keyframes average that error down. In camera k, with T_co_k = (R_k, t_k)
/// and the detected centre d_k, the fit is yaw G_R as object_detection_gauge, then s and
/// h = s g_t minimising sum_k |s t_k + R_k h - d_k|^2 / |d_k|^2 + scale_ridge (s - 1)^2: a
/// detection's error grows with its range, and the ridge is a prior on the current scale, so
/// scale_ridge = (sigma_detection / sigma_scale)^2 with both relative: 0.7 for 5 % range
/// errors of the 3D boxes against 6 % of the depth map (the oracle's levels; DD3D's and BTS's).
/// It also decides the degenerate case of an object that keeps its place relative to the
/// camera. s is clamped to [1/1.25, 1.25].
struct ObjectGauge {
  SE3 G;             ///< (g_R, g_t) in the object frame
  double scale = 1.0;
};
ObjectGauge object_similarity_gauge(const Map& map, const std::map<long, SE3>& keyframe_poses,
                                    const std::map<long, SE3>& keyframe_detections,
                                    double scale_ridge = 0.7);

/// Applies a similarity gauge: at keyframe k, T_co_k = (R_k, t_k) -> (R_k g_R, s (t_k + R_k
/// g_t)) (so T_wo_k = T_wc_k T_co_k'), points p_o -> s g_R^T (p_o - g_t), and the current pose
/// and velocity as apply_object_gauge with the translation scaled by s. Keyframes missing from
/// the map keep the rigid part only.
void apply_object_gauge(ObjectState& object, const Map& map, const ObjectGauge& gauge);

/// The foreground part of one object local BA. Use: collect, then give it storage with bind,
/// then add_residuals for each solve, classify between them, and finish.
class ObjectBundleAdjustment {
 public:
  /// Every argument must outlive the object.
  ObjectBundleAdjustment(const Config& config, const Map& map, ObjectMap& objects);

  /// Chooses F', the objects, their pose blocks, points and observations around `kf`.
  void collect(const KeyFrame& kf);
  /// Keyframes whose camera pose the foreground residuals use (ascending id).
  const std::vector<long>& camera_keyframes() const { return camera_keyframes_; }
  int num_pose_blocks() const { return static_cast<int>(poses_.size()) + 1; }
  int num_point_blocks() const { return static_cast<int>(points_.size()); }
  bool empty() const { return observations_.empty(); }

  /// Writes the initial object poses (7 doubles each, num_pose_blocks of them; the first is
  /// a constant identity camera for the held T_co blocks) into `pose_storage` and the points
  /// (3 each) into `point_storage`; `camera_pose` gives the 7-double T_cw block of each
  /// keyframe of camera_keyframes(), whose values must be set. Also marks the observations
  /// that fail to evaluate (a point behind a camera) as not valid.
  void bind(double* pose_storage, double* point_storage,
            const std::function<double*(long)>& camera_pose);
  /// Adds the valid e_fg residuals (with a Huber loss of `huber_delta`, <= 0 for none) and the
  /// priors to `problem`, and holds the held poses; this object owns the cost functions until
  /// it is destroyed. The camera blocks' constancy is the caller's.
  void add_residuals(BundleProblem& problem, double huber_delta);
  /// Marks the observations with chi2 > 5.991 (or failing) as not valid; with `reset`, first
  /// marks every observation valid.
  void classify(bool reset);
  /// After the camera poses are written back to the map: writes the object poses and points
  /// back to the object map, erases the observations left not
  /// valid (and points left with none), takes the gauge step, and sets the current pose of an
  /// object whose current frame is kf's to its optimised keyframe pose. Objects and points the
  /// object tracker erased during the solve (thread mode) are left out.
  void finish();

  const ObjectBaStats& stats() const { return stats_; }

 private:
  struct PoseBlock {
    int track_id;
    long kf_id;
    bool held;  ///< the object's gauge: a constant T_co block seen through the identity camera
    bool has_detection;
    SE3 T_det;            ///< the keyframe's 3D detection, when has_detection
    double* params = nullptr;
  };
  struct PointBlock {
    int track_id;
    long point_id;
    double* params = nullptr;
  };
  /// The keypoint's measurement is copied by collect, so that add_residuals and classify read
  /// no map (thread mode runs them without the map lock: local_bundle_adjustment.h).
  struct Observation {
    int pose;   ///< index into poses_
    int point;  ///< index into points_
    long kf_id;
    int index;  ///< keypoint index in the keyframe
    Eigen::Vector2d uv = Eigen::Vector2d::Zero();
    double inv_sigma = 1.0;
    double* camera = nullptr;
    bool valid = true;
    std::unique_ptr<ceres::CostFunction> cost;  ///< set by bind
  };
  double chi2_of(const Observation& o) const;
  /// Owns a prior's cost function for the object's lifetime and returns it.
  ceres::CostFunction* keep(ceres::CostFunction* prior);

  const Config& config_;
  const Map& map_;
  ObjectMap& objects_;
  long kf_id_ = -1, kf_frame_id_ = -1;
  std::vector<long> camera_keyframes_;
  std::function<double*(long)> camera_pose_;
  double* identity_camera_ = nullptr;
  std::vector<PoseBlock> poses_;
  std::vector<PointBlock> points_;
  std::vector<Observation> observations_;
  std::vector<int> object_ids_;  ///< track ids of the objects in the problem, ascending
  std::vector<std::unique_ptr<ceres::CostFunction>> priors_;  ///< of every add_residuals
  ObjectBaStats stats_;
};

}  // namespace motslam
