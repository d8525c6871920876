#pragma once

// Settings of the SLAM system (System, Tracker, LocalMapper, ObjectTracker), with ORB-SLAM3's
// values as defaults where it has one.
//
// Every scalar setting is listed once, in visit_config_fields below: its name, where it lives
// (a member pointer), the range it must lie in and a one-line description. That one table
// drives Config::check(), the Python bindings (attributes and docstrings), the settings files
// written by `motslam run` and the archive of System::save, so a new setting cannot be
// forgotten in one of them. Measurements behind the defaults are in docs/experiments.md.

#include <limits>
#include <string>
#include <type_traits>

#include "motslam/features/orb_extractor.h"
#include "motslam/geometry/camera.h"
#include "motslam/objects/sort_tracker.h"
#include "motslam/objects/standing_object_fusion.h"
#include "motslam/objects/static_objects.h"
#include "motslam/objects/world3d_tracker.h"
#include "motslam/optimization/pose_optimizer.h"

namespace motslam {

/// How points are made. kMotslam (default) and kRgbd take the first map from the depth map and
/// lift the close keypoints of each new keyframe from depth (within close_depth, at least 100,
/// as ORB-SLAM3 RGB-D); kMotslam also triangulates the others with its covisible keyframes in
/// the local mapper, kRgbd (the paper's "ORB-SLAM3 RGB-D with estimated depth" baseline, with
/// no dynamic handling) does not. kMono ignores depth, initialises from two views and
/// triangulates every new point.
enum class Mode { kMotslam, kRgbd, kMono };

/// "motslam" | "rgbd" | "mono".
std::string mode_name(Mode mode);
/// Inverse of mode_name; throws std::invalid_argument naming the accepted values.
Mode mode_from_name(const std::string& name);

/// How kMotslam turns detections into tracks. kSort2d (default): SORT on the 2D boxes, the
/// paper's (sort_tracker.h). kWorld3d: AB3DMOT's 3D filter and GIoU in the SLAM world frame,
/// with a low-score stage; 2D IoU for detections without a 3D box (world3d_tracker.h).
enum class Association { kSort2d, kWorld3d };

/// "sort2d" | "world3d".
std::string association_name(Association association);
/// Inverse of association_name; throws std::invalid_argument naming the accepted values.
Association association_from_name(const std::string& name);

/// Where a keyframe's local mapping runs. kInline (default): inside the step that made it, so
/// runs are deterministic (the bit-for-bit tests use it). kThread: on its own thread
/// (slam/mapping_thread.h), as ORB-SLAM3's LocalMapping, so a step never waits for a local BA;
/// the result then depends on the timing of the two threads.
enum class Mapping { kInline, kThread };

/// "inline" | "thread".
std::string mapping_name(Mapping mapping);
/// Inverse of mapping_name; throws std::invalid_argument naming the accepted values.
Mapping mapping_from_name(const std::string& name);

struct Config {
  /// Pinhole camera of the input images (KITTI tracking's P2 by default).
  PinholeCamera camera{721.5377, 721.5377, 609.5593, 172.854, 1242, 375};
  OrbConfig orb;
  Mode mode = Mode::kMotslam;
  Mapping mapping = Mapping::kInline;
  double fps = 10.0;

  // --- depth ---
  double min_depth = 0.1;
  double max_depth = 80.0;
  /// ORB-SLAM's mThDepth (40 baselines of a stereo rig): close points drive the keyframe
  /// decision and are lifted first into new points.
  double close_depth = 20.0;

  // --- initialisation ---
  int init_min_depth_features = 500;
  int mono_init_min_matches = 100;
  int mono_init_min_points = 50;

  // --- tracking ---
  double motion_search_radius = 7.0;
  int motion_min_matches = 20;
  double motion_search_radius_mono = 15.0;
  /// ORB-SLAM's th for RGB-D: the radius is th * (2.5 when seen almost head-on, else 4) * the
  /// scale of the predicted level.
  double local_search_radius = 3.0;
  int min_pose_inliers = 10;
  int reference_min_matches = 15;
  int min_tracked_inliers = 30;
  int max_local_keyframes_tracking = 80;
  int local_map_neighbours = 10;
  /// A repeated or skipped frame, or a sudden jolt, leaves the constant-velocity prior with few
  /// inliers; the frame is then tracked again without the prior and the better solution kept.
  double prior_check_ratio = 0.5;
  /// Repetitive facades give many inliers at a wrong pose; the depth of the inliers tells the
  /// two apart (also used by relocalisation).
  double depth_check_tolerance = 0.2;
  double depth_check_max_fraction = 0.3;
  double relocalization_margin = 1.2;

  // --- relocalisation and recovery ---
  int relocalization_keyframes = 10;
  double relocalization_ratio = 0.75;
  int relocalization_min_matches = 15;
  int pnp_iterations = 300;
  double pnp_reprojection_error = 4.0;
  int pnp_min_inliers = 10;
  int relocalization_min_inliers = 50;
  int relocalization_max_frames = 5;

  // --- keyframes ---
  double keyframe_ratio = 0.75;
  double keyframe_ratio_mono = 0.9;
  /// The mapper runs inside the step, so ORB-SLAM's "mapper idle" condition becomes a least
  /// number of frames between keyframes; monocular forward motion otherwise makes almost every
  /// frame a keyframe (docs/experiments.md, "Monocular keyframe spacing on KITTI odometry 06").
  int keyframe_min_frames = 0;
  int keyframe_min_frames_mono = 3;
  double keyframe_urgent_ratio_mono = 0.5;
  int close_tracked_min = 100;
  int close_untracked_min = 70;
  int keyframe_min_new_points = 100;

  // --- objects (kMotslam only; kRgbd, the paper's baseline, and kMono ignore detections) ---
  double min_detection_score = 0.9;
  Association association = Association::kSort2d;
  SortConfig sort;
  double sort_low_score = 0.9;
  /// world3d association (world3d_tracker.h); its high score is min_detection_score.
  double world3d_giou_threshold = -0.2;
  double world3d_iou_threshold = 0.3;
  double world3d_low_score = 0.9;
  double world3d_max_distance = 10.0;
  /// 4, not AB3DMOT's 2: +0.3 3D MOTA on the replays of 0000-0010 (docs/experiments.md,
  /// "World-frame 3D association").
  int world3d_max_age = 4;
  int world3d_min_hits = 3;
  /// The object states (points, object BA, standing-object fusion) feed their boxes and
  /// velocities back into the world3d filters (world3d_tracker.h, fuse). Off: it lost 0.1 3D
  /// MOTA and 2.3 sAMOTA on the real replays (docs/experiments.md, "State feedback into the
  /// world3d filters").
  bool world3d_state_feedback = false;
  /// Keypoints on a mask's border (ORB corners sit on silhouettes) otherwise leak into the
  /// background (docs/experiments.md, "Mask margin and missed-track labels on dense traffic").
  int mask_margin_px = 10;
  /// Detectors miss a car for a few frames, and its points would then enter the background map.
  int missed_track_frames = 4;
  int report_missed_frames = 0;

  // --- object states, foreground points and the object local BA (kMotslam only) ---
  bool object_states = true;
  /// The edges of a car mix in the depth of the street behind it.
  double object_depth_edge_ratio = 0.1;
  int object_depth_edge_radius_px = 2;
  double object_box_margin = 0.3;
  double object_search_radius_px = 7.0;
  int object_min_points_pose = 8;
  double object_velocity_smoothing = 0.5;
  bool object_ba = true;
  int object_ba_max_keyframes = 5;
  /// Ablations, off by default to follow the paper.
  bool object_ba_detection_prior = false;
  double object_prior_sigma_translation = 1.0;
  double object_prior_sigma_rotation = 0.2;
  bool object_ba_smoothness_prior = false;
  double object_smoothness_sigma_translation = 0.2;
  double object_smoothness_sigma_rotation = 0.05;
  /// Output only: the points' object frame and the BA keep the points' pose.
  bool object_output_fusion = true;
  bool report_tentative_objects = false;
  /// 0.05 is the monocular level of the oracle's Box3DNoise (docs/design.md section 6); a
  /// LiDAR detector (PointRCNN) is nearer 0.02 (docs/experiments.md, "Output fusion: how far
  /// to trust points and detections").
  double object_detection_depth_sigma = 0.05;
  /// Far parked cars have too few points for a pose of their own; all their detections so far,
  /// fused in the world frame, place them better than the last one (docs/experiments.md,
  /// "Standing-object fusion").
  double object_standing_fusion_max_speed = 4.0;
  /// Keeping parked cars out of the background loses the texture of streets lined with them.
  /// Off by default: after a sudden camera jump along a row of identical parked cars the camera
  /// can lock onto the next car (docs/experiments.md, "Static objects on streets of parked
  /// cars"). The speed ratio absorbs the depth map's scale error, which makes a static object
  /// seem to move.
  double static_object_max_speed = 0.0;
  double static_object_speed_ratio = 0.15;
  double static_object_window = 1.0;
  int static_object_min_samples = 5;

  // --- local mapping ---
  /// Off by default: along facades that repeat, a sudden jump locks onto the wrong period
  /// (docs/experiments.md, "Point fusion between keyframes").
  bool fuse_points = false;
  /// ORB-SLAM RGB-D's bf / fx (KITTI's stereo rig).
  double virtual_baseline = 0.54;
  int covisibility_min_weight = 15;
  int max_local_keyframes_ba = 20;
  int max_fixed_keyframes_ba = -1;
  /// ORB-SLAM3's local BA: one robust round of 10 iterations, then the outliers are erased
  /// (ORB-SLAM2's 5 robust + 10 refining cost a third more for the same accuracy:
  /// docs/experiments.md, "Keyframe and BA cost").
  int ba_iterations_robust = 10;
  int ba_iterations_refine = 0;
  /// The local BA's function_tolerance (Ceres' name): a round stops once an iteration lowers the
  /// cost by less than this fraction. 1e-3 rather than Ceres' 1e-6 cuts a keyframe's mapping
  /// by a fifth to a half, for the same synthetic APE and 3D MOTA and a real APE within a few
  /// percent (docs/experiments.md, "Keyframe and BA cost").
  double ba_function_tolerance = 1e-3;
  int ba_threads = 1;
  /// The local BA in Ceres instead of the built-in Schur-complement solver (bundle_problem.h),
  /// which follows Ceres' steps without its per-residual bookkeeping.
  bool ba_use_ceres = false;
  double cull_found_ratio = 0.25;
  int cull_min_observations = 2;
  double keyframe_redundancy = 0.9;
  /// ORB-SLAM's keyframe culling rarely fires in forward motion, so an exploring run's map
  /// grows with the distance driven; a bound makes the camera forget the places it left.
  int max_keyframes = 0;

  /// Throws std::invalid_argument "Config.<name>: expected <form>, got <value>" for the first
  /// setting out of its range (visit_config_fields) or breaking a rule between settings
  /// (min_fast <= ini_fast, min_depth < max_depth, max_keyframes 0 or at least
  /// max_local_keyframes_ba). The camera checks itself when it is made.
  void check() const;
};

// --- the components' options, made from the settings in one place ---

StaticObjectOptions static_object_options(const Config& config);
StandingObjectFusionOptions standing_object_fusion_options(const Config& config);
World3dOptions world3d_options(const Config& config);
/// SortTracker's high score: min_detection_score when sort_low_score is under it (the
/// low-score stage on), else 0.
double sort_high_score(const Config& config);
/// The pose-only optimisation of an object on its foreground points.
PoseOptimizerOptions object_pose_options(const Config& config);

// --- the field table ---

/// The range a numeric setting must lie in; every real must also be finite.
struct Range {
  double lo = -std::numeric_limits<double>::infinity();
  double hi = std::numeric_limits<double>::infinity();
  bool lo_open = false;  ///< lo itself is outside
  bool hi_open = false;  ///< hi itself is outside
  /// Appended to the expected form in error messages: the unit, or what a special value means.
  const char* note = "";

  bool contains(double v) const {
    return (lo_open ? v > lo : v >= lo) && (hi_open ? v < hi : v <= hi);
  }
  static constexpr Range any(const char* note = "") {
    return {-std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity(),
            false, false, note};
  }
  static constexpr Range at_least(double lo, const char* note = "") {
    return {lo, std::numeric_limits<double>::infinity(), false, false, note};
  }
  static constexpr Range above(double lo, const char* note = "") {
    return {lo, std::numeric_limits<double>::infinity(), true, false, note};
  }
  static constexpr Range closed(double lo, double hi, const char* note = "") {
    return {lo, hi, false, false, note};
  }
  /// (lo, hi]: ratios and weights that may not be zero.
  static constexpr Range left_open(double lo, double hi, const char* note = "") {
    return {lo, hi, true, false, note};
  }
};

/// "an integer >= 1", "a number in (0, 1] (m)", "a finite number (<= 0: off)": the form a
/// value of type T in `range` takes, as error messages say it.
std::string expected_form(const Range& range, bool is_integer);

/// A real number as error messages write it: the shortest text that reads back as `v`, as
/// Python's repr writes a float (1.0, 0.25, 1e-05, inf, nan).
std::string number_text(double v);

/// A setting that is a member of Config itself.
template <typename T>
struct ConfigField {
  const char* name;
  T Config::*member;
  Range range;
  const char* doc;

  using group_type = Config;
  using value_type = T;
  static constexpr const char* group = "";
  T& of(Config& c) const { return c.*member; }
  const T& of(const Config& c) const { return c.*member; }
};

/// A setting of a nested settings struct (Config::orb, Config::sort).
template <typename Group, typename T>
struct GroupField {
  const char* group;  ///< "orb" or "sort": the struct's member name in Config
  const char* name;
  Group Config::*group_member;
  T Group::*member;
  Range range;
  const char* doc;
  /// Python binds the group's settings as attributes of Config itself (Config.n_features);
  /// otherwise as a struct of their own (Config.sort.max_age).
  bool flat_in_python;

  using group_type = Group;
  using value_type = T;

  T& of(Config& c) const { return (c.*group_member).*member; }
  const T& of(const Config& c) const { return (c.*group_member).*member; }
};

/// "orb.n_features" or "fps": the setting's key in settings files and archives.
template <typename F>
std::string field_key(const F& f) {
  return f.group[0] == '\0' ? std::string(f.name) : std::string(f.group) + "." + f.name;
}

/// "n_features", "sort.max_age" or "fps": the setting's attribute path from a Python Config.
template <typename T>
std::string python_path(const ConfigField<T>& f) {
  return f.name;
}
template <typename G, typename T>
std::string python_path(const GroupField<G, T>& f) {
  return f.flat_in_python ? std::string(f.name) : field_key(f);
}

/// Calls v(field) for every scalar (bool, int, double) setting of Config, in the order
/// settings files list them. The camera and the mode are not scalars and are handled by each
/// user of the table.
template <typename V>
void visit_config_fields(V&& v) {
  using R = Range;
  using C = Config;
  auto orb = [](const char* name, auto OrbConfig::*m, R r, const char* doc) {
    return GroupField<OrbConfig, std::remove_reference_t<decltype(std::declval<OrbConfig>().*m)>>{
        "orb", name, &Config::orb, m, r, doc, true};
  };
  auto sort = [](const char* name, auto SortConfig::*m, R r, const char* doc) {
    return GroupField<SortConfig,
                      std::remove_reference_t<decltype(std::declval<SortConfig>().*m)>>{
        "sort", name, &Config::sort, m, r, doc, false};
  };
  auto f = [](const char* name, auto C::*m, R r, const char* doc) {
    return ConfigField<std::remove_reference_t<decltype(std::declval<C>().*m)>>{name, m, r, doc};
  };
  const R yes_no = R::any();  // booleans have no range

  // ORB features.
  v(orb("n_features", &OrbConfig::n_features, R::at_least(1), "ORB keypoints per frame."));
  v(orb("scale_factor", &OrbConfig::scale_factor, R::above(1.0), "ORB pyramid scale step."));
  v(orb("n_levels", &OrbConfig::n_levels, R::at_least(1), "ORB pyramid levels."));
  v(orb("ini_fast", &OrbConfig::ini_fast, R::closed(1, 255), "FAST threshold tried first."));
  v(orb("min_fast", &OrbConfig::min_fast, R::closed(1, 255, "<= ini_fast"),
        "FAST threshold of a cell where ini_fast finds nothing."));
  v(f("fps", &C::fps, R::above(0.0, "Hz"),
      "Frame rate; a keyframe is forced after this many frames (ORB-SLAM's mMaxFrames)."));
  // Depth.
  v(f("min_depth", &C::min_depth, R::at_least(0.0, "m"), "Depths <= this (m) are none."));
  v(f("max_depth", &C::max_depth, R::above(0.0, "m; > min_depth"),
      "Depths > this (m) are none."));
  v(f("close_depth", &C::close_depth, R::above(0.0, "m"),
      "Keypoints nearer than this (m) are close: they drive the keyframe decision and are "
      "lifted first."));
  // Initialisation.
  v(f("init_min_depth_features", &C::init_min_depth_features, R::at_least(1),
      "Keypoints with depth needed to make the first map from one frame."));
  v(f("mono_init_min_matches", &C::mono_init_min_matches, R::at_least(1),
      "Two-view initialisation: matches needed to keep the reference frame (ORB-SLAM: 100)."));
  v(f("mono_init_min_points", &C::mono_init_min_points, R::at_least(1),
      "Two-view initialisation: points shared after the global BA, else undone (ORB-SLAM: "
      "50)."));
  // Tracking.
  v(f("motion_search_radius", &C::motion_search_radius, R::above(0.0, "px"),
      "Motion-model search radius (level-0 px, doubled once when too few matches; ORB-SLAM: "
      "7 with depth)."));
  v(f("motion_min_matches", &C::motion_min_matches, R::at_least(0),
      "Matches below which the motion-model search radius is doubled."));
  v(f("motion_search_radius_mono", &C::motion_search_radius_mono, R::above(0.0, "px"),
      "The motion-model search radius in mono mode (ORB-SLAM: 15)."));
  v(f("local_search_radius", &C::local_search_radius, R::above(0.0),
      "Local-map search radius factor (ORB-SLAM's th: 3 for RGB-D)."));
  v(f("min_pose_inliers", &C::min_pose_inliers, R::at_least(1),
      "Inliers the motion-model or reference-keyframe pose needs."));
  v(f("reference_min_matches", &C::reference_min_matches, R::at_least(1),
      "Descriptor matches against the reference keyframe needed to try its pose (ORB-SLAM: "
      "15)."));
  v(f("min_tracked_inliers", &C::min_tracked_inliers, R::at_least(1),
      "Inliers after the local-map search for the frame to be tracked (ORB-SLAM: 30)."));
  v(f("max_local_keyframes_tracking", &C::max_local_keyframes_tracking, R::at_least(1),
      "Largest number of keyframes in the tracking local map (ORB-SLAM: 80)."));
  v(f("local_map_neighbours", &C::local_map_neighbours, R::at_least(0),
      "Neighbour keyframes taken from each keyframe of the tracking local map (ORB-SLAM: "
      "10)."));
  v(f("prior_check_ratio", &C::prior_check_ratio,
      R::any("<= 0 switches the prior check off"),
      "Motion-model inliers below this fraction of the last frame's trigger the prior check: "
      "the frame is tracked again without the prior (<= 0: off)."));
  v(f("depth_check_tolerance", &C::depth_check_tolerance, R::above(0.0, "relative depth error"),
      "Relative depth error beyond which an inlier disagrees with its depth."));
  v(f("depth_check_max_fraction", &C::depth_check_max_fraction, R::closed(0.0, 1.0),
      "Largest fraction of depth-disagreeing inliers accepted."));
  v(f("relocalization_margin", &C::relocalization_margin, R::above(0.0),
      "In the prior check, relocalisation replaces the best hypothesis along the motion only "
      "with this many times its score."));
  // Relocalisation and recovery.
  v(f("relocalization_keyframes", &C::relocalization_keyframes, R::at_least(0),
      "Keyframes tried when relocalising (the reference, then the newest)."));
  v(f("relocalization_ratio", &C::relocalization_ratio, R::left_open(0.0, 1.0),
      "Ratio test of relocalisation's brute-force matching (ORB-SLAM: 0.75)."));
  v(f("relocalization_min_matches", &C::relocalization_min_matches,
      R::at_least(4, "PnP needs 4 points"),
      "Matches a keyframe needs to be tried by relocalisation (ORB-SLAM: 15)."));
  v(f("pnp_iterations", &C::pnp_iterations, R::at_least(1),
      "RANSAC iterations of relocalisation's PnP (ORB-SLAM: 300)."));
  v(f("pnp_reprojection_error", &C::pnp_reprojection_error, R::above(0.0, "px"),
      "Inlier reprojection error of relocalisation's PnP (level-0 px)."));
  v(f("pnp_min_inliers", &C::pnp_min_inliers, R::at_least(4, "PnP needs 4 points"),
      "Least PnP inliers (ORB-SLAM: 10)."));
  v(f("relocalization_min_inliers", &C::relocalization_min_inliers, R::at_least(1),
      "Inliers needed to accept a relocalisation, and in the fps frames after it (ORB-SLAM: "
      "50)."));
  v(f("relocalization_max_frames", &C::relocalization_max_frames, R::at_least(0),
      "Lost frames before a new map is started at the predicted pose."));
  // Keyframes.
  v(f("keyframe_ratio", &C::keyframe_ratio, R::left_open(0.0, 1.0),
      "Tracked points vs the reference keyframe's below which a keyframe is made (ORB-SLAM: "
      "0.75 with depth)."));
  v(f("keyframe_ratio_mono", &C::keyframe_ratio_mono, R::left_open(0.0, 1.0),
      "The same in mono mode (ORB-SLAM: 0.9)."));
  v(f("keyframe_min_frames", &C::keyframe_min_frames, R::at_least(0),
      "Least frames between keyframes (with depth)."));
  v(f("keyframe_min_frames_mono", &C::keyframe_min_frames_mono, R::at_least(0),
      "Least frames between keyframes (mono)."));
  v(f("keyframe_urgent_ratio_mono", &C::keyframe_urgent_ratio_mono, R::closed(0.0, 1.0),
      "Mono: a keyframe regardless of the spacing below this tracked fraction."));
  v(f("close_tracked_min", &C::close_tracked_min, R::at_least(0),
      "A keyframe is needed when fewer close points than this are tracked ... (ORB-SLAM: "
      "100)."));
  v(f("close_untracked_min", &C::close_untracked_min, R::at_least(0),
      "... and more close keypoints than this are not (ORB-SLAM: 70)."));
  v(f("keyframe_min_new_points", &C::keyframe_min_new_points, R::at_least(0),
      "New points per keyframe from depth: every close one, at least this many (ORB-SLAM: "
      "100)."));
  // Objects.
  v(f("min_detection_score", &C::min_detection_score, R::closed(0.0, 1.0),
      "motslam mode: detections below this score are dropped before SORT (the paper: 0.9)."));
  v(sort("iou_threshold", &SortConfig::iou_threshold, R::closed(0.0, 1.0),
         "Matches with IoU below this are rejected."));
  v(sort("max_age", &SortConfig::max_age, R::at_least(0),
         "The paper's delta: a track unseen for more frames than this is erased."));
  v(sort("min_hits", &SortConfig::min_hits, R::at_least(0),
         "Matches in a row (after the creating detection) before confirmation."));
  v(sort("class_aware", &SortConfig::class_aware, yes_no,
         "A detection only matches tracks of its label."));
  v(sort("persistent_confirmation", &SortConfig::persistent_confirmation, yes_no,
         "A confirmed track stays confirmed until erased."));
  v(f("sort_low_score", &C::sort_low_score, R::closed(0.0, 1.0),
      "association sort2d: detections from this score up to min_detection_score may extend "
      "tracks the first stage left unmatched (ByteTrack's second stage) but never start one; "
      ">= min_detection_score: off (the paper)."));
  v(f("world3d_giou_threshold", &C::world3d_giou_threshold, R::closed(-1.0, 1.0),
      "association world3d: 3D pairs with GIoU below this are not matched."));
  v(f("world3d_iou_threshold", &C::world3d_iou_threshold, R::closed(0.0, 1.0),
      "association world3d: 2D pairs (a detection or track without a 3D box) with IoU below "
      "this are not matched."));
  v(f("world3d_low_score", &C::world3d_low_score, R::closed(0.0, 1.0),
      "association world3d: detections from this score up to min_detection_score may extend "
      "unmatched tracks (a second stage) but never start one; >= min_detection_score: off."));
  v(f("world3d_max_distance", &C::world3d_max_distance, R::above(0.0, "m"),
      "association world3d: 3D pairs with centres further apart (m) are not matched."));
  v(f("world3d_max_age", &C::world3d_max_age, R::at_least(0),
      "association world3d: a track unseen for more frames than this is erased."));
  v(f("world3d_min_hits", &C::world3d_min_hits, R::at_least(0),
      "association world3d: matches in a row (after the creating detection) before "
      "confirmation."));
  v(f("world3d_state_feedback", &C::world3d_state_feedback, yes_no,
      "association world3d: a track's 3D filter also fuses its object's velocity (zero for a "
      "standing-fused object), and its pose from points or the object BA when the frame has "
      "no 3D box for the track."));
  v(f("mask_margin_px", &C::mask_margin_px, R::at_least(0, "px"),
      "Dilation (px) of masks (or boxes) when labelling keypoints."));
  v(f("missed_track_frames", &C::missed_track_frames, R::at_least(0),
      "A confirmed track missed for at most this many frames labels the keypoints in its "
      "predicted box."));
  v(f("report_missed_frames", &C::report_missed_frames, R::at_least(0),
      "A confirmed track matched at least twice and missed by the detector for at most this "
      "many frames is still reported, with its predicted box and its object state (AB3DMOT "
      "reports its tracks for max_age - 1 missed frames); 0: matched tracks only (the paper)."));
  v(f("object_states", &C::object_states, yes_no,
      "motslam mode: estimate each confirmed track's 3D state (pose, size, velocity, "
      "foreground points); False: 2D tracks only."));
  v(f("object_depth_edge_ratio", &C::object_depth_edge_ratio,
      R::above(0.0, "fraction of the keypoint's depth"),
      "A foreground keypoint is lifted only when every valid depth of its window is within "
      "this fraction of its own depth."));
  v(f("object_depth_edge_radius_px", &C::object_depth_edge_radius_px, R::at_least(0, "px"),
      "Half size r (px) of that (2r+1)^2 depth window."));
  v(f("object_box_margin", &C::object_box_margin, R::at_least(0.0, "m"),
      "Lifted points must lie in the object's 3D box grown by this (m) per side."));
  v(f("object_search_radius_px", &C::object_search_radius_px, R::above(0.0, "px"),
      "Projection-search radius of object points (px, times the keypoint's scale)."));
  v(f("object_min_points_pose", &C::object_min_points_pose,
      R::at_least(3, "a pose needs 3 points"),
      "Matched foreground points needed for a point-based object pose."));
  v(f("object_velocity_smoothing", &C::object_velocity_smoothing, R::left_open(0.0, 1.0),
      "Exponential smoothing a of the object velocity: v = a measured + (1-a) v."));
  v(f("object_output_fusion", &C::object_output_fusion, yes_no,
      "Report a point-posed object's centre fused with the frame's 3D detection by their "
      "uncertainties (the points' pose otherwise)."));
  v(f("report_tentative_objects", &C::report_tentative_objects, yes_no,
      "Also report tentative (not yet confirmed) tracks in out.objects, posed from their "
      "detection."));
  v(f("object_detection_depth_sigma", &C::object_detection_depth_sigma,
      R::above(0.0, "fraction of the range"),
      "Sd of a 3D detection's centre along the ray, fraction of its range (0.05 monocular, "
      "about 0.02 LiDAR); a fifth of it across the ray."));
  v(f("object_standing_fusion_max_speed", &C::object_standing_fusion_max_speed,
      R::any("m/s; <= 0 switches it off"),
      "m/s: an object posed from its 3D detection alone whose detected centres move slower "
      "reports their fusion over time (parked cars); <= 0: off."));
  v(f("object_ba", &C::object_ba, yes_no,
      "Object local bundle adjustment on each keyframe (e_bg + e_fg)."));
  v(f("object_ba_max_keyframes", &C::object_ba_max_keyframes, R::at_least(1),
      "Newest keyframes per object in the object BA's foreground set F'."));
  v(f("object_ba_detection_prior", &C::object_ba_detection_prior, yes_no,
      "Ablation: a prior tying keyframe object poses to their 3D detections."));
  v(f("object_prior_sigma_translation", &C::object_prior_sigma_translation, R::above(0.0, "m"),
      "Sigma (m) of the detection prior's translation."));
  v(f("object_prior_sigma_rotation", &C::object_prior_sigma_rotation, R::above(0.0, "rad"),
      "Sigma (rad) of the detection prior's rotation."));
  v(f("object_ba_smoothness_prior", &C::object_ba_smoothness_prior, yes_no,
      "Ablation: a constant-velocity prior on consecutive keyframe object poses."));
  v(f("object_smoothness_sigma_translation", &C::object_smoothness_sigma_translation,
      R::above(0.0, "m"), "Sigma (m) of the smoothness prior's translation."));
  v(f("object_smoothness_sigma_rotation", &C::object_smoothness_sigma_rotation,
      R::above(0.0, "rad"), "Sigma (rad) of the smoothness prior's rotation."));
  v(f("static_object_max_speed", &C::static_object_max_speed,
      R::any("m/s; <= 0 switches static objects off"),
      "motslam mode: an object whose world centre moves slower than max(this, "
      "static_object_speed_ratio * camera speed) (m/s) over the window is static and its "
      "keypoints return to the camera tracking and the background map (parked cars); <= 0 "
      "(the default for now) switches this off."));
  v(f("static_object_speed_ratio", &C::static_object_speed_ratio,
      R::at_least(0.0, "of the camera's speed"),
      "Static bound relative to the camera's speed: the depth map's scale error makes a "
      "static object seem to move by a few per cent of it."));
  v(f("static_object_window", &C::static_object_window, R::above(0.0, "s"),
      "Seconds of object positions behind the static test (least-squares slope)."));
  v(f("static_object_min_samples", &C::static_object_min_samples,
      R::at_least(2, "a slope needs 2 positions"),
      "Positions (spanning half the window) needed before an object can be found static."));
  // Local mapping.
  v(f("fuse_points", &C::fuse_points, yes_no,
      "Fuse new keyframes' points with their neighbours' (ORB-SLAM's SearchInNeighbors)."));
  v(f("virtual_baseline", &C::virtual_baseline, R::any("m; <= 0 leaves depth out of the BA"),
      "Virtual stereo baseline (m) of the depth residual in local BA; <= 0 leaves depth out."));
  v(f("covisibility_min_weight", &C::covisibility_min_weight, R::at_least(1),
      "Covisibility edges need this many shared points (ORB-SLAM: 15)."));
  v(f("max_local_keyframes_ba", &C::max_local_keyframes_ba, R::at_least(1),
      "Keyframes optimised in local BA: the new one and its best covisible neighbours."));
  v(f("max_fixed_keyframes_ba", &C::max_fixed_keyframes_ba,
      R::any("< 0: twice the free keyframes"),
      "Fixed keyframes in local BA, those seeing most local points first (< 0: twice the "
      "free ones)."));
  v(f("ba_iterations_robust", &C::ba_iterations_robust, R::at_least(0),
      "Levenberg-Marquardt iterations of the local BA's robust round (ORB-SLAM3: 10; "
      "ORB-SLAM2: 5)."));
  v(f("ba_iterations_refine", &C::ba_iterations_refine, R::at_least(0),
      "Iterations of a second round, without outliers or robust loss (0, as ORB-SLAM3: "
      "none; ORB-SLAM2: 10)."));
  v(f("ba_function_tolerance", &C::ba_function_tolerance, R::above(0.0, "a fraction of the cost"),
      "The local BA's rounds stop once an iteration lowers the cost by less than this "
      "fraction (Ceres' function_tolerance; its default is 1e-6)."));
  v(f("ba_threads", &C::ba_threads, R::at_least(1),
      "Ceres threads of the local BA (1: with the mapping thread, the tracking keeps the other "
      "core); the built-in solver uses one."));
  v(f("ba_use_ceres", &C::ba_use_ceres, yes_no,
      "Solve the local BA with Ceres' DENSE_SCHUR, the reference, instead of the built-in "
      "Schur-complement Levenberg-Marquardt that follows its steps."));
  v(f("cull_found_ratio", &C::cull_found_ratio, R::closed(0.0, 1.0),
      "A recent point is culled when found/visible falls below this (ORB-SLAM: 0.25) ..."));
  v(f("cull_min_observations", &C::cull_min_observations, R::at_least(0),
      "... or when, two keyframes after its creation, fewer keyframes observe it."));
  v(f("keyframe_redundancy", &C::keyframe_redundancy, R::above(0.0, "> 1: never culled"),
      "A keyframe is culled when this fraction of its points is seen by >= 3 other keyframes "
      "at the same or a finer scale (ORB-SLAM: 0.9; > 1: never)."));
  v(f("max_keyframes", &C::max_keyframes,
      R::at_least(0, "0: unlimited, else >= max_local_keyframes_ba"),
      "Bounded map: most keyframes kept, the oldest outside the local window erased first "
      "(0: unlimited; else >= max_local_keyframes_ba)."));
}

}  // namespace motslam
