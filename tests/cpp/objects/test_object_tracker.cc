// ObjectTracker on a synthetic scene: a box moving sideways past a static camera, its textured
// face (anchored to the box) in front of a textured background 30 m away, with exact depth.
// Association across a gap, point-based poses against noisy detections, the heading flip, and
// the lifting rules (depth edges, the box) are checked against the known geometry.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "motslam/geometry/box3d.h"
#include "motslam/config.h"
#include "motslam/map/frame.h"
#include "motslam/map/keyframe.h"
#include "motslam/map/object_map.h"
#include "motslam/objects/object_tracker.h"

namespace motslam {
namespace {

constexpr int kW = 640, kH = 480;
constexpr double kF = 400.0, kCx = 319.5, kCy = 239.5;
constexpr double kBoxH = 1.5, kBoxW = 1.8, kBoxL = 4.0;
constexpr double kCentreY = 0.3, kCentreZ = 6.0;
constexpr double kFaceZ = kCentreZ - 0.5 * kBoxW;  // the face towards the camera
constexpr double kBackgroundDepth = 30.0;
constexpr int kTrack = 1;
constexpr int kLabelMargin = 12;  // px: labels reach into the background, as dilated masks do

PinholeCamera camera() { return PinholeCamera(kF, kF, kCx, kCy, kW, kH); }

OrbConfig orb() { return OrbConfig{1000, 1.2, 8, 20, 7}; }

Config config() {
  Config c;
  c.camera = camera();
  c.orb = orb();
  return c;
}

cv::Mat texture(int seed) {
  cv::Mat noise(kH, kW, CV_8UC1);
  cv::RNG rng(seed);
  rng.fill(noise, cv::RNG::UNIFORM, 0, 256);
  cv::Mat image;
  cv::GaussianBlur(noise, image, cv::Size(5, 5), 1.5);
  return image;
}

// Box centre x (camera frame) at frame t: 3 m/s sideways at 10 Hz.
double centre_x(int t) { return -1.5 + 0.3 * t; }

Box3d true_box(int t) {
  Box3d b;
  b.location = Eigen::Vector3d(centre_x(t), kCentreY + 0.5 * kBoxH, kCentreZ);
  b.h = kBoxH;
  b.w = kBoxW;
  b.l = kBoxL;
  b.ry = 0.0;
  return b;
}

// The camera's pose in the world: arbitrary but fixed (the images do not depend on it).
SE3 T_cw() {
  return SE3(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitY()).toRotationMatrix(),
             Eigen::Vector3d(1.0, -0.5, 2.0));
}

SE3 true_T_wo(int t) { return T_cw().inverse() * true_box(t).pose(); }

// The face's image rectangle at frame t (pixels, floating).
cv::Rect2d face_rect(int t) {
  const double u0 = kCx + kF * (centre_x(t) - 0.5 * kBoxL) / kFaceZ;
  const double u1 = kCx + kF * (centre_x(t) + 0.5 * kBoxL) / kFaceZ;
  const double v0 = kCy + kF * (kCentreY - 0.5 * kBoxH) / kFaceZ;
  const double v1 = kCy + kF * (kCentreY + 0.5 * kBoxH) / kFaceZ;
  return {u0, v0, u1 - u0, v1 - v0};
}

struct Scene {
  cv::Mat image, depth;
};

Scene render(int t, bool object_visible = true) {
  static const cv::Mat background = texture(1);
  static const cv::Mat face = texture(2);
  Scene s;
  s.image = background.clone();
  s.depth = cv::Mat(kH, kW, CV_32FC1, cv::Scalar(kBackgroundDepth));
  if (!object_visible) return s;
  const double shift = kF * centre_x(t) / kFaceZ;
  cv::Mat moved;
  const cv::Mat A = (cv::Mat_<double>(2, 3) << 1, 0, shift, 0, 1, 0);
  cv::warpAffine(face, moved, A, face.size(), cv::INTER_LINEAR, cv::BORDER_REFLECT);
  const cv::Rect2d r = face_rect(t);
  for (int v = 0; v < kH; ++v) {
    for (int u = 0; u < kW; ++u) {
      if (u >= r.x && u < r.x + r.width && v >= r.y && v < r.y + r.height) {
        s.image.at<std::uint8_t>(v, u) = moved.at<std::uint8_t>(v, u);
        s.depth.at<float>(v, u) = static_cast<float>(kFaceZ);
      }
    }
  }
  return s;
}

struct View {
  Frame frame;
  cv::Mat depth;
};

View make_view(int t, bool labelled = true) {
  static const OrbExtractor extractor(orb());
  const Scene s = render(t);
  Frame f(t, 0.1 * t, s.image, s.depth, extractor, camera(), 0.1, 80.0);
  f.set_T_cw(T_cw());
  const cv::Rect2d r = face_rect(t);
  for (int i = 0; labelled && i < f.size(); ++i) {
    const Eigen::Vector2d uv = f.uv(i);
    if (uv.x() >= r.x - kLabelMargin && uv.x() < r.x + r.width + kLabelMargin &&
        uv.y() >= r.y - kLabelMargin && uv.y() < r.y + r.height + kLabelMargin) {
      f.set_label(i, kTrack);
    }
  }
  return {f, s.depth};
}

ObjectMeasurement detected(const Box3d& box) {
  ObjectMeasurement m;
  m.track_id = kTrack;
  m.label = 0;
  m.confirmed = true;
  m.detected = true;
  m.box3d = box.to_vector();
  return m;
}

ObjectMeasurement missed() {
  ObjectMeasurement m;
  m.track_id = kTrack;
  m.confirmed = true;
  return m;
}

double translation_error(const SE3& a, const SE3& b) {
  return (a.translation() - b.translation()).norm();
}

// The first keyframe: an exact detection, points lifted from depth.
struct Started {
  ObjectMap map;
  ObjectTracker tracker;
  explicit Started(const Config& c) : tracker(c, map) {
    const View v = make_view(0);
    tracker.track(v.frame, v.depth, {detected(true_box(0))});
    tracker.process_keyframe(KeyFrame(0, v.frame));
  }
};

TEST(ObjectTracker, LiftsSmoothFaceKeypointsInsideTheBoxOnly) {
  const Config c = config();
  ObjectMap map;
  ObjectTracker tracker(c, map);
  const View v = make_view(0);
  tracker.track(v.frame, v.depth, {detected(true_box(0))});
  const ObjectState* o = map.find(kTrack);
  ASSERT_NE(o, nullptr);
  ASSERT_TRUE(o->has_pose);
  EXPECT_EQ(o->source, ObjectPoseSource::kDetection);
  EXPECT_TRUE(o->dims.isApprox(Eigen::Vector3d(kBoxH, kBoxW, kBoxL)));
  EXPECT_LT(translation_error(o->T_wo, true_T_wo(0)), 1e-9);

  const KeyFrame kf(0, v.frame);
  tracker.process_keyframe(kf);
  const int created = tracker.last_created_points();
  EXPECT_EQ(map.num_points(), created);
  EXPECT_EQ(map.objects_of(0), std::set<int>({kTrack}));
  EXPECT_EQ(o->keyframe_poses.count(0), 1u);
  EXPECT_EQ(o->keyframe_detections.count(0), 1u);

  // Labelled keypoints: on the face away from its border, near the border, and background.
  const cv::Rect2d r = face_rect(0);
  const double edge = c.object_depth_edge_radius_px + 1.0;
  int interior = 0, near_edge = 0, background = 0;
  for (int i = 0; i < v.frame.size(); ++i) {
    if (v.frame.label(i) != kTrack) continue;
    const Eigen::Vector2d uv = v.frame.uv(i);
    const bool in = uv.x() >= r.x && uv.x() < r.x + r.width && uv.y() >= r.y &&
                    uv.y() < r.y + r.height;
    const double to_border = std::min({std::abs(uv.x() - r.x), std::abs(uv.x() - r.x - r.width),
                                       std::abs(uv.y() - r.y), std::abs(uv.y() - r.y - r.height)});
    if (to_border <= edge) {
      ++near_edge;
    } else if (in) {
      ++interior;
    } else {
      ++background;
    }
  }
  EXPECT_GT(interior, 50);
  EXPECT_GT(near_edge, 3);
  EXPECT_GT(background, 10);
  // Every interior keypoint is lifted, nothing else; the points lie on the face.
  EXPECT_GE(created, interior);
  EXPECT_LE(created, interior + near_edge);
  for (const auto& [id, p] : o->points) {
    EXPECT_NEAR(p->p_o.z(), -0.5 * kBoxW, 1e-3);
    EXPECT_LE(std::abs(p->p_o.x()), 0.5 * kBoxL + 0.05);
    EXPECT_LE(std::abs(p->p_o.y()), 0.5 * kBoxH + 0.05);
    const int kp = p->observations.at(0);
    const Eigen::Vector2d uv = v.frame.uv(kp);
    EXPECT_TRUE(uv.x() > r.x + c.object_depth_edge_radius_px - 1 &&
                uv.x() < r.x + r.width - c.object_depth_edge_radius_px + 1);
  }

  // Without the edge test the border keypoints come in, the background ones still stay out
  // (outside the box); without the box test too, the background is lifted.
  Config no_edges = c;
  no_edges.object_depth_edge_ratio = 1e9;
  Started a(no_edges);
  EXPECT_GT(a.tracker.last_created_points(), created);
  EXPECT_LE(a.tracker.last_created_points(), interior + near_edge);
  Config no_box = no_edges;
  no_box.object_box_margin = 1e3;
  Started b(no_box);
  EXPECT_GE(b.tracker.last_created_points(), interior + near_edge + background - 2);
}

TEST(ObjectTracker, AssociatesAcrossAGapFromTheDetectionPose) {
  Started s(config());
  // Three frames without a detection nor labels (the object is predicted with zero velocity,
  // 0.9 m behind the truth by frame 4), then a detection.
  for (int t = 1; t <= 3; ++t) {
    const View v = make_view(t, false);
    s.tracker.track(v.frame, v.depth, {missed()});
    EXPECT_EQ(s.map.find(kTrack)->source, ObjectPoseSource::kPredicted);
    EXPECT_EQ(s.map.find(kTrack)->num_tracked_points, 0);
  }
  const View v = make_view(4);
  s.tracker.track(v.frame, v.depth, {detected(true_box(4))});
  const ObjectFrameResult& r = s.tracker.last_results().at(kTrack);
  const ObjectState& o = *s.map.find(kTrack);
  // About 170 points on the face; most of them are visible (the face moved 94 px to the right).
  ASSERT_GT(r.inliers.size(), 25u) << o.points.size() << " points, " << r.num_matches
                                   << " matches";
  // The matches are the keypoints where the points really are (to the keypoint's level's
  // precision), on the object.
  const SE3 T_co = T_cw() * true_T_wo(4);
  int right = 0;
  for (const auto& [point_id, kp] : r.inliers) {
    const Eigen::Vector2d uv = camera().project(T_co * o.points.at(point_id)->p_o);
    if ((uv - v.frame.uv(kp)).norm() < 2.0 * v.frame.scale_factor(v.frame.octave(kp))) ++right;
    EXPECT_EQ(v.frame.label(kp), kTrack);
  }
  EXPECT_GE(right, 0.95 * static_cast<double>(r.inliers.size()));
  EXPECT_EQ(o.source, ObjectPoseSource::kPoints);
  EXPECT_EQ(o.num_tracked_points, static_cast<int>(r.inliers.size()));
  EXPECT_LT(translation_error(o.T_wo, true_T_wo(4)), 0.05);
  // Points matched now carry the frame; a keyframe gives them a second observation.
  s.tracker.process_keyframe(KeyFrame(1, v.frame));
  int twice = 0;
  for (const auto& [id, p] : o.points) twice += p->observations.size() == 2 ? 1 : 0;
  EXPECT_EQ(twice, static_cast<int>(r.inliers.size()));
  EXPECT_EQ(s.map.object_covisibles(1), std::vector<long>({0}));
}

TEST(ObjectTracker, PointPoseBeatsANoisyDetection) {
  Started s(config());
  double det_error = 0.0, point_error = 0.0;
  for (int t = 1; t <= 6; ++t) {
    Box3d noisy = true_box(t);
    const double sign = t % 2 == 0 ? 1.0 : -1.0;
    noisy.location += Eigen::Vector3d(0.05 * sign, 0.03, 0.3 * sign);  // mostly depth
    noisy.ry += 0.05 * sign;
    noisy.l *= 1.1;
    const View v = make_view(t);
    s.tracker.track(v.frame, v.depth, {detected(noisy)});
    const ObjectState& o = *s.map.find(kTrack);
    const ObjectFrameResult& r = s.tracker.last_results().at(kTrack);
    ASSERT_TRUE(r.T_wo_detection.has_value());
    EXPECT_EQ(o.source, ObjectPoseSource::kPoints) << "frame " << t;
    det_error += translation_error(*r.T_wo_detection, true_T_wo(t));
    point_error += translation_error(o.T_wo, true_T_wo(t));
  }
  EXPECT_GT(det_error / 6, 0.25);
  EXPECT_LT(point_error / 6, 0.05);
  // The velocity (3 m/s along the camera's x) comes from measured poses.
  const ObjectState& o = *s.map.find(kTrack);
  const Eigen::Vector3d v_c = T_cw().rotation() * o.linear_velocity_w();
  EXPECT_NEAR(v_c.x(), 3.0, 0.3);
  EXPECT_NEAR(v_c.z(), 0.0, 0.3);
  // The size is the median of the measured ones (6 of 7 are 10 % long).
  EXPECT_NEAR(o.dims(2), 1.1 * kBoxL, 1e-9);
}

TEST(ObjectTracker, FlippedHeadingIsTurnedBack) {
  Started s(config());
  Box3d flipped = true_box(1);
  flipped.ry = wrap_angle(flipped.ry + M_PI + 0.05);
  const View v = make_view(1);
  s.tracker.track(v.frame, v.depth, {detected(flipped)});
  const ObjectFrameResult& r = s.tracker.last_results().at(kTrack);
  ASSERT_TRUE(r.T_wo_detection.has_value());
  const Eigen::Matrix3d R = true_T_wo(1).rotation().transpose() * r.T_wo_detection->rotation();
  EXPECT_NEAR(Eigen::AngleAxisd(R).angle(), 0.05, 1e-6);
  EXPECT_LT(translation_error(*r.T_wo_detection, true_T_wo(1)), 1e-9);
  // The points still match from the turned box.
  EXPECT_EQ(s.map.find(kTrack)->source, ObjectPoseSource::kPoints);
}

TEST(ObjectTracker, ObjectsFollowTheirTracks) {
  ObjectMap map;
  ObjectTracker tracker(config(), map);
  const View v = make_view(0);
  ObjectMeasurement unconfirmed = detected(true_box(0));
  unconfirmed.confirmed = false;
  tracker.track(v.frame, v.depth, {unconfirmed});
  EXPECT_EQ(map.find(kTrack), nullptr);
  tracker.track(v.frame, v.depth, {detected(true_box(0))});
  tracker.process_keyframe(KeyFrame(0, v.frame));
  ASSERT_NE(map.find(kTrack), nullptr);
  EXPECT_GT(map.num_points(), 0);
  // A keyframe of another frame is ignored.
  tracker.process_keyframe(KeyFrame(1, make_view(1).frame));
  EXPECT_TRUE(map.objects_of(1).empty());
  // A track without a 3D box so far has no pose.
  ObjectMeasurement no_box = detected(true_box(0));
  no_box.track_id = 2;
  no_box.box3d.reset();
  tracker.track(v.frame, v.depth, {detected(true_box(0)), no_box});
  ASSERT_NE(map.find(2), nullptr);
  EXPECT_FALSE(map.find(2)->has_pose);
  EXPECT_EQ(map.find(2)->source, ObjectPoseSource::kNone);
  // Gone from SORT: the object and its points are erased.
  const auto point = map.find(kTrack)->points.begin()->second;
  tracker.track(v.frame, v.depth, {no_box});
  EXPECT_EQ(map.find(kTrack), nullptr);
  EXPECT_TRUE(point->bad);
  EXPECT_EQ(map.num_points(), 0);
}

TEST(ObjectTracker, SmoothDepthFlags) {
  View v = make_view(0);
  const std::vector<bool> flags = smooth_depth_flags(v.frame, v.depth, 2, 0.1, 0.1, 80.0, false);
  const cv::Rect2d r = face_rect(0);
  for (int i = 0; i < v.frame.size(); ++i) {
    const Eigen::Vector2d uv = v.frame.uv(i);
    const double dx = std::min(std::abs(uv.x() - r.x), std::abs(uv.x() - r.x - r.width));
    const double dy = std::min(std::abs(uv.y() - r.y), std::abs(uv.y() - r.y - r.height));
    const bool rows = uv.y() > r.y - 4 && uv.y() < r.y + r.height + 4;
    const bool cols = uv.x() > r.x - 4 && uv.x() < r.x + r.width + 4;
    if ((dx > 4 || !rows) && (dy > 4 || !cols)) {
      EXPECT_TRUE(flags[i]) << uv.transpose();
    } else if ((dx < 1 && rows) || (dy < 1 && cols)) {
      EXPECT_FALSE(flags[i]) << uv.transpose();
    }
  }
  EXPECT_TRUE(std::any_of(flags.begin(), flags.end(), [](bool b) { return b; }));
  const std::vector<bool> none = smooth_depth_flags(v.frame, cv::Mat(), 2, 0.1, 0.1, 80.0, false);
  EXPECT_TRUE(std::none_of(none.begin(), none.end(), [](bool b) { return b; }));
}

}  // namespace
}  // namespace motslam

namespace motslam {
namespace {

// The information-weighted centre against Monte Carlo draws of both errors at the modelled
// levels: fused RMS below both inputs', and the rotation kept from the points.
TEST(FuseDetectionCentre, BeatsBothInputsAtTheModelledNoise) {
  std::mt19937 rng(7);
  std::normal_distribution<double> n01(0.0, 1.0);
  const Eigen::Vector3d camera_w(1.0, -0.5, 2.0);
  const SE3 R_only(rot_y(0.4), Eigen::Vector3d::Zero());
  for (const double range : {8.0, 20.0, 35.0}) {
    for (const int num_points : {12, 60}) {
      const Eigen::Vector3d u = Eigen::Vector3d(0.3, 0.05, 1.0).normalized();
      const Eigen::Vector3d a = u.cross(Eigen::Vector3d::UnitY()).normalized();
      const Eigen::Vector3d b = u.cross(a);
      const Eigen::Vector3d truth = camera_w + range * u;
      const double s_along = std::max(0.05 * range, 0.05);
      const double s_across = std::max(0.01 * range, 0.05);
      const double s_p = (0.3 + 0.03 * range) * std::sqrt(50.0 / num_points);
      double e_det = 0.0, e_pts = 0.0, e_fused = 0.0;
      const int n = 4000;
      for (int k = 0; k < n; ++k) {
        const Eigen::Vector3d c_d =
            truth + s_along * n01(rng) * u + s_across * (n01(rng) * a + n01(rng) * b);
        const Eigen::Vector3d c_p =
            truth + s_p * Eigen::Vector3d(n01(rng), n01(rng), n01(rng));
        const SE3 fused = fuse_detection_centre(SE3(R_only.rotation(), c_p), num_points,
                                                SE3(rot_y(1.0), c_d), camera_w, 0.05);
        ASSERT_TRUE(fused.rotation().isApprox(R_only.rotation(), 1e-12));
        e_det += (c_d - truth).squaredNorm();
        e_pts += (c_p - truth).squaredNorm();
        e_fused += (fused.translation() - truth).squaredNorm();
      }
      e_det = std::sqrt(e_det / n);
      e_pts = std::sqrt(e_pts / n);
      e_fused = std::sqrt(e_fused / n);
      // Never worse than the better input; well below it where the two are comparable.
      const double ratio = std::max(e_det, e_pts) / std::min(e_det, e_pts);
      EXPECT_LT(e_fused, (ratio < 2.0 ? 0.85 : 0.99) * std::min(e_det, e_pts))
          << "range " << range << " points " << num_points << ": det " << e_det << " pts "
          << e_pts << " fused " << e_fused;
    }
  }
}

// Along the ray the detection is weak, across it strong: a detection 2 m deeper but exact
// across the ray moves a 0.5 m lateral points error nearly all the way back, the depth little.
TEST(FuseDetectionCentre, TrustsTheDetectionAcrossTheRayMoreThanAlongIt) {
  const Eigen::Vector3d camera_w = Eigen::Vector3d::Zero();
  const Eigen::Vector3d truth(0.0, 0.0, 20.0);
  const SE3 points(Eigen::Matrix3d::Identity(), truth + Eigen::Vector3d(0.5, 0.0, 0.0));
  const SE3 detection(Eigen::Matrix3d::Identity(), truth + Eigen::Vector3d(0.0, 0.0, 2.0));
  const Eigen::Vector3d c =
      fuse_detection_centre(points, 50, detection, camera_w, 0.05).translation();
  EXPECT_LT(std::abs(c.x()), 0.15);  // lateral: sd 0.2 m (detection) vs 0.9 m (points)
  EXPECT_GT(c.z() - truth.z(), 0.3);  // along: sd 1.0 m vs 0.9 m, about half way
  EXPECT_LT(c.z() - truth.z(), 1.3);
  // Many points: the points win; a zero sigma leaves the points' pose as it is.
  const Eigen::Vector3d c_many =
      fuse_detection_centre(points, 5000, detection, camera_w, 0.05).translation();
  EXPECT_LT((c_many - points.translation()).norm(), 0.15);
  EXPECT_TRUE(fuse_detection_centre(points, 50, detection, camera_w, 0.0)
                  .translation()
                  .isApprox(points.translation()));
}

// fuse_outputs on a tracked frame: an object posed from its points gets a fused output
// between its pose and the detection; with object_output_fusion off, none.
TEST(ObjectTracker, FuseOutputsOnlyForPointPosedObjects) {
  for (const bool on : {true, false}) {
    Config c = config();
    c.object_output_fusion = on;
    Started s(c);
    Box3d noisy = true_box(1);
    noisy.location += Eigen::Vector3d(0.0, 0.0, 0.6);
    const View v = make_view(1);
    s.tracker.track(v.frame, v.depth, {detected(noisy)});
    s.tracker.fuse_outputs(T_cw());
    const ObjectState& o = *s.map.find(kTrack);
    ASSERT_EQ(o.source, ObjectPoseSource::kPoints);
    const ObjectFrameResult& r = s.tracker.last_results().at(kTrack);
    if (!on) {
      EXPECT_FALSE(r.T_wo_output.has_value());
      continue;
    }
    ASSERT_TRUE(r.T_wo_output.has_value());
    const double to_points = translation_error(*r.T_wo_output, o.T_wo);
    const double to_det = translation_error(*r.T_wo_output, *r.T_wo_detection);
    const double gap = translation_error(o.T_wo, *r.T_wo_detection);
    EXPECT_GT(gap, 0.5);
    EXPECT_NEAR(to_points + to_det, gap, 0.05);  // on the segment between them (along the ray)
    EXPECT_GT(to_points, 0.05);
    EXPECT_GT(to_det, 0.05);
    EXPECT_TRUE(r.T_wo_output->rotation().isApprox(o.T_wo.rotation(), 1e-12));
  }
}

}  // namespace
}  // namespace motslam
