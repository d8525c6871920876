#pragma once

// Settings of the SLAM system (System, Tracker, LocalMapper), with ORB-SLAM3's values as
// defaults where it has one.

#include <string>

#include "motslam/geometry/camera.h"
#include "motslam/features/orb_extractor.h"
#include "motslam/objects/sort_tracker.h"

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

struct Config {
  /// Pinhole camera of the input images (KITTI tracking's P2 by default).
  PinholeCamera camera{721.5377, 721.5377, 609.5593, 172.854, 1242, 375};
  OrbConfig orb;
  Mode mode = Mode::kMotslam;
  /// Frame rate (Hz): a keyframe is forced after this many frames (ORB-SLAM's mMaxFrames).
  double fps = 10.0;

  // --- depth ---
  /// Depths outside (min_depth, max_depth] metres are treated as missing.
  double min_depth = 0.1;
  double max_depth = 80.0;
  /// Keypoints nearer than this are "close" (ORB-SLAM's mThDepth, 40 baselines of a stereo
  /// rig); they drive the keyframe decision and are lifted first into new points.
  double close_depth = 20.0;

  // --- initialisation ---
  /// The first map is made from the first frame with at least this many keypoints with depth.
  int init_min_depth_features = 500;
  /// Monocular (two-view) initialisation: a reference frame needs more keypoints than this and
  /// is replaced when fewer descriptor matches than this link it to the current frame
  /// (ORB-SLAM: 100).
  int mono_init_min_matches = 100;
  /// The two initial keyframes must share at least this many points after the global BA, or
  /// the initialisation is undone (ORB-SLAM: 50).
  int mono_init_min_points = 50;

  // --- tracking ---
  /// Projection-search radius of the motion model, level-0 pixels at octave 0 (ORB-SLAM: 7
  /// with depth, 15 monocular); doubled once when fewer than motion_min_matches are found.
  double motion_search_radius = 7.0;
  int motion_min_matches = 20;
  /// The same radius in kMono (ORB-SLAM: 15).
  double motion_search_radius_mono = 15.0;
  /// Projection-search radius factor against the local map (ORB-SLAM's th: 3 for RGB-D); the
  /// radius is th * (2.5 when seen almost head-on, else 4) * scale of the predicted level.
  double local_search_radius = 3.0;
  /// Matches (inliers) needed by the motion-model / reference-keyframe step.
  int min_pose_inliers = 10;
  /// Descriptor matches against the reference keyframe needed to try that pose (ORB-SLAM: 15).
  int reference_min_matches = 15;
  /// Inliers after the local-map search for the frame to be tracked (ORB-SLAM: 30).
  int min_tracked_inliers = 30;
  /// Largest number of keyframes in the tracking local map (ORB-SLAM: 80).
  int max_local_keyframes_tracking = 80;
  /// Neighbour keyframes taken from each keyframe of the tracking local map (ORB-SLAM: 10).
  int local_map_neighbours = 10;
  /// Check of the motion prior: a frame tracked through the constant-velocity model with fewer
  /// than this fraction of the last frame's inliers (a repeated or skipped frame, a sudden jolt)
  /// is tracked again without the prior (relocalisation against the reference and recent
  /// keyframes) and the solution with more inliers is kept. <= 0 disables the check.
  double prior_check_ratio = 0.5;
  /// With depth, an inlier whose predicted depth differs from the measured one by more than
  /// this fraction is inconsistent. The prior check also fires when more than
  /// depth_check_max_fraction of the inliers with depth are, and it ranks its hypotheses (the
  /// motion prior, 0, 2, 3, 4 and -1 times the velocity, relocalisation) by inliers minus
  /// inconsistent ones: repetitive facades otherwise give many inliers at a wrong pose.
  /// Relocalisation rejects a solution with more than this fraction inconsistent too.
  double depth_check_tolerance = 0.2;
  double depth_check_max_fraction = 0.3;
  /// In the prior check, relocalisation (which ignores the prior) replaces the best hypothesis
  /// along the motion only when its score is this many times higher and it does not put the
  /// camera back by more than one frame's motion.
  double relocalization_margin = 1.2;

  // --- relocalisation and recovery ---
  /// Keyframes tried when relocalising: the reference keyframe, then the newest ones.
  int relocalization_keyframes = 10;
  /// Brute-force descriptor matching against a keyframe's points (ORB-SLAM's SearchByBoW in
  /// Relocalization: ratio 0.75, TH_LOW); a keyframe needs this many matches to be tried (15).
  double relocalization_ratio = 0.75;
  int relocalization_min_matches = 15;
  /// PnP RANSAC (cv::solvePnPRansac, EPnP): iterations, inlier reprojection error (level-0 px)
  /// and least inliers (ORB-SLAM: 300 iterations, 10 inliers).
  int pnp_iterations = 300;
  double pnp_reprojection_error = 4.0;
  int pnp_min_inliers = 10;
  /// Inliers needed to accept a relocalisation, and after the local-map search in the fps frames
  /// that follow it (ORB-SLAM: 50).
  int relocalization_min_inliers = 50;
  /// Lost frames (relocalisation failing) before a new map is started: from the frame's depth
  /// (kMotslam, kRgbd) or by a new two-view initialisation (kMono), anchored at the
  /// constant-velocity prediction so that the trajectory stays continuous.
  int relocalization_max_frames = 5;

  // --- keyframes ---
  /// Tracked points vs reference keyframe's (ORB-SLAM: 0.75 with depth, 0.9 monocular).
  double keyframe_ratio = 0.75;
  double keyframe_ratio_mono = 0.9;
  /// The synchronous mapper is always idle, so ORB-SLAM's "mapper idle" condition becomes a
  /// least number of frames since the last keyframe (ORB-SLAM's mMinFrames is 0). Monocular
  /// frames otherwise almost all become keyframes in forward motion (0.3 s per frame); KITTI
  /// seq06 frames 0-50: 50 keyframes, Sim3 APE 0.037 % with 0; 21 and 0.056 % with 3.
  int keyframe_min_frames = 0;
  int keyframe_min_frames_mono = 3;
  /// Monocular: below this fraction of the reference keyframe's tracked points a keyframe is
  /// made even before keyframe_min_frames_mono frames passed.
  double keyframe_urgent_ratio_mono = 0.5;
  /// A keyframe is needed when fewer than close_tracked_min close points are tracked and more
  /// than close_untracked_min close keypoints are not (ORB-SLAM: 100 and 70).
  int close_tracked_min = 100;
  int close_untracked_min = 70;
  /// New points per keyframe from depth: every close one, at least this many (ORB-SLAM: 100).
  int keyframe_min_new_points = 100;

  // --- objects (kMotslam only; kRgbd, the paper's baseline, and kMono ignore detections) ---
  /// Detections scoring below this are dropped before SORT (the paper: 0.9).
  double min_detection_score = 0.9;
  /// SORT on the kept detections' 2D boxes.
  SortConfig sort;
  /// Instance masks are dilated by this many pixels when labelling keypoints (boxes, when the
  /// frame has no masks, are grown by it). Labelled keypoints (a confirmed track's id, or
  /// kUnconfirmedLabel on a detected object without one) stay out of pose optimisation, depth
  /// lifting and background triangulation. 10 px: keypoints on a mask's border (ORB corners
  /// sit on silhouettes) otherwise leak into the background; on `dense` (oracle masks, 60
  /// frames) the APE went from about 24 % of path at 2 px to 0.7-1.1 %.
  int mask_margin_px = 10;
  /// A confirmed track (matched at least twice) missed for at most this many frames labels
  /// the keypoints in its predicted box (0: only this frame's detections label keypoints).
  /// 4: detectors miss a car for a few frames, and its points then enter the background map.
  int missed_track_frames = 4;

  // --- object states, foreground points and the object local BA (kMotslam only) ---
  /// Estimate each confirmed track's 3D state (pose, size, velocity, foreground points). Off:
  /// 2D tracks only (the MOT stage alone).
  bool object_states = true;
  /// A foreground keypoint is lifted only where the depth map is smooth: the depths in the
  /// (2r+1)^2 window around it (r = object_depth_edge_radius_px) stay within this fraction of
  /// the keypoint's depth (edges of a car mix in the street behind it).
  double object_depth_edge_ratio = 0.1;
  int object_depth_edge_radius_px = 2;
  /// Lifted points must fall inside the object's 3D box grown by this margin (m) on each side.
  double object_box_margin = 0.3;
  /// Radius (px, times the keypoint's scale) of the projection search of object points.
  double object_search_radius_px = 7.0;
  /// Matched foreground points needed for a point-based pose of the object in a frame.
  int object_min_points_pose = 8;
  /// Exponential smoothing of the object velocity: v = a * measured + (1 - a) * v.
  double object_velocity_smoothing = 0.5;
  /// Object local bundle adjustment on each keyframe (the paper's e_bg + e_fg).
  bool object_ba = true;
  /// Newest keyframes per object in the foreground set F' of the object local BA.
  int object_ba_max_keyframes = 5;
  /// Ablation options, off by default to follow the paper: a weak prior tying each keyframe
  /// object pose to its 3D detection, and a smoothness (constant-velocity) prior on consecutive
  /// keyframe object poses. Sigmas in metres and radians.
  bool object_ba_detection_prior = false;
  double object_prior_sigma_translation = 1.0;
  double object_prior_sigma_rotation = 0.2;
  bool object_ba_smoothness_prior = false;
  double object_smoothness_sigma_translation = 0.2;
  double object_smoothness_sigma_rotation = 0.05;
  /// The reported pose of an object posed from its points (or the object BA) in a frame that
  /// also has its 3D detection: the two centres fused by their uncertainties (information
  /// weighted mean, ObjectTracker::fuse_outputs; the rotation stays the points'). Off: the
  /// points' pose as it is. Internal states (the points' object frame, the BA) are unchanged.
  bool object_output_fusion = true;
  /// Also report tentative tracks (created, not yet confirmed by SORT's min_hits) in the frames
  /// their detection matched, posed from that detection (StepResult.objects[k].confirmed is
  /// false). Off, as SORT and the paper: a track's first detection is not reported.
  bool report_tentative_objects = false;
  /// Standard deviation of a 3D detection's centre along the viewing ray, as a fraction of its
  /// range (across the ray: a fifth of it; at least 0.05 m each). 0.05: the monocular level of
  /// docs/design.md section 6 (the oracle's Box3DNoise); a LiDAR detector (PointRCNN) is nearer
  /// 0.02.
  double object_detection_depth_sigma = 0.05;
  /// The reported centre of an object posed from its 3D detection alone (too few points, as
  /// far cars): while its detected centres so far move slower than this (m/s, least squares),
  /// all of them fused by their uncertainties in the world frame (StandingObjectFusion: parked
  /// cars); its last detection otherwise. <= 0: always the last detection.
  double object_standing_fusion_max_speed = 4.0;
  /// Static objects (parked cars): an object whose world centre (from its own foreground
  /// points or the object BA) moved slower than max(static_object_max_speed,
  /// static_object_speed_ratio * camera speed) over the last static_object_window seconds
  /// (least-squares slope of at least static_object_min_samples positions spanning half the
  /// window) returns its keypoints to the camera tracking and the background map. Keeping
  /// parked cars out loses the texture of streets lined with them (`parked`, 60 frames, seeds
  /// 0 and 1: camera SE3 APE 1.56x and 1.57x the rgbd baseline's with this off, 1.28x and
  /// 1.47x on; examples/eval_motslam_vs_rgbd.py). The ratio absorbs the depth map's scale
  /// error, which makes a static object seem to move by a few per cent of the camera's speed;
  /// 0.5 m/s is well below any moving car's speed. A 0.5 s window (3 samples) and a 0.3 ratio
  /// flag more parked cars sooner but measured no better.
  /// static_object_max_speed <= 0 turns the feature off; OFF BY DEFAULT for now (0.5 m/s is
  /// the measured setting): after a sudden 5 m camera jump along a row of parked cars
  /// (test_system_degenerate.py::test_sudden_large_motion_with_static_objects) the camera
  /// locks onto the next, identical car and the pose stays behind: 1.6 m error (0.09 m with
  /// this off; 5.2 m before the motion-prior check counted label-0 inliers only). Until a jump
  /// is placed on label-0 keypoints alone, the feature stays opt-in.
  double static_object_max_speed = 0.0;
  double static_object_speed_ratio = 0.15;
  double static_object_window = 1.0;
  int static_object_min_samples = 5;

  // --- local mapping ---
  /// Fuse each new keyframe's points with its neighbours' (ORB-SLAM's SearchInNeighbors): a
  /// point seen again from a new keyframe keeps one identity instead of being triangulated
  /// twice. OFF BY DEFAULT: on, a sudden 5.5 m jump along a street whose facades repeat every
  /// 7.8 m locks onto the wrong facade period (test_system_recovery.py::
  /// test_sudden_large_motion_is_found: 6.4 m error, 0.10 m off), and 3 skipped frames in
  /// motslam mode end 0.74 m off, against 0.47 m without the skip (0.2 m more allowed). Camera
  /// APE with it on (60 frames, seeds 0-4, both modes fusing: examples/eval_motslam_vs_rgbd.py
  /// --seeds 0 1 2 3 4 on a build with this default flipped, as --set reaches motslam only):
  /// mixed (parked Sim3 % of path 0.27 0.17 0.40 0.13 0.21, off 0.25 0.21 0.47 0.11 0.17), the
  /// rgbd baseline better on parked seed 2 (0.16 against 0.38).
  bool fuse_points = false;
  /// Virtual stereo baseline (m) of the depth residual in local BA (ORB-SLAM RGB-D's bf / fx;
  /// KITTI's stereo rig by default); <= 0 leaves depth out of the BA.
  double virtual_baseline = 0.54;
  /// Covisibility edges need this many shared points (ORB-SLAM: 15).
  int covisibility_min_weight = 15;
  /// Keyframes optimised in local BA: the new one and its best covisible neighbours.
  int max_local_keyframes_ba = 20;
  /// Fixed keyframes in local BA (the second ring, those seeing most local points first);
  /// < 0: twice the number of free keyframes.
  int max_fixed_keyframes_ba = -1;
  /// Levenberg-Marquardt iterations of the two local-BA rounds (ORB-SLAM: 5 and 10).
  int ba_iterations_robust = 5;
  int ba_iterations_refine = 10;
  /// A recent point is culled when found/visible < this (ORB-SLAM: 0.25) ...
  double cull_found_ratio = 0.25;
  /// ... or when, two keyframes after its creation, fewer keyframes than this observe it.
  int cull_min_observations = 2;
  /// A keyframe is culled when this fraction of its points is seen by >= 3 other keyframes at
  /// the same or a finer scale (ORB-SLAM: 0.9).
  double keyframe_redundancy = 0.9;
  /// A bounded map for long runs (0: unlimited): after each keyframe's local mapping, while
  /// the map holds more keyframes than this, the oldest one outside the local BA's window (the
  /// new keyframe, which is the tracker's reference and made from its last frame, and its
  /// max_local_keyframes_ba - 1 best covisible keyframes) is erased with the points only it
  /// observed. An exploring camera then forgets the places it left. Must be 0 or at least
  /// max_local_keyframes_ba (System refuses a Config otherwise).
  int max_keyframes = 0;
};

}  // namespace motslam
