// The object local BA (object_bundle_adjustment.h inside LocalMapper::local_bundle_adjustment)
// on a synthetic scene built here: keyframes moving forward along z among static background
// points, and a car-sized object moving at constant velocity with 60 points on its visible
// faces. The images are black with a Gaussian dot at each (noisy) projection, so the ORB
// keypoints, which are the observations, lie at the projections plus the noise.

#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <memory>
#include <random>
#include <set>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "motslam/config.h"
#include "motslam/map/frame.h"
#include "motslam/map/keyframe.h"
#include "motslam/slam/local_mapper.h"
#include "motslam/map/map.h"
#include "motslam/map/map_point.h"
#include "motslam/optimization/object_bundle_adjustment.h"
#include "motslam/map/object_map.h"
#include "motslam/optimization/object_reprojection_error.h"
#include "motslam/optimization/se3_manifold.h"

namespace motslam {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr int kTrack = 1;
constexpr int kKeyframes = 6;

PinholeCamera scene_camera() { return PinholeCamera(700.0, 700.0, 479.5, 269.5, 960, 540); }

OrbConfig scene_orb() { return OrbConfig{1500, 1.2, 8, 20, 7}; }

Config scene_config() {
  Config c;
  c.mode = Mode::kMotslam;
  c.camera = scene_camera();
  c.orb = scene_orb();
  return c;
}

SE3 random_motion(std::mt19937& rng, double metres, double radians) {
  std::normal_distribution<double> n(0.0, 1.0);
  const Eigen::Vector3d t(n(rng), n(rng), n(rng)), w(n(rng), n(rng), n(rng));
  SE3::Tangent xi;
  xi << metres * t.normalized(), radians * w.normalized();
  return SE3::exp(xi);
}

SE3::Tangent gaussian_motion(std::mt19937& rng, double sigma_t, double sigma_r) {
  std::normal_distribution<double> n(0.0, 1.0);
  SE3::Tangent xi;
  xi << sigma_t * n(rng), sigma_t * n(rng), sigma_t * n(rng), sigma_r * n(rng), sigma_r * n(rng),
      sigma_r * n(rng);
  return xi;
}

/// The ground truth and the map built from it.
struct Scene {
  std::vector<SE3> T_cw, T_wo;  // per keyframe (truth)
  std::vector<Eigen::Vector3d> p_w, p_o;
  Map map;
  ObjectMap objects;
  std::vector<std::shared_ptr<KeyFrame>> kfs;
  std::vector<long> point_ids;  // object point id of p_o[j] (-1 when never observed)
  long outlier_point = -1;      // with an outlier: the object point and keyframe
  long outlier_kf = -1;
};

struct SceneOptions {
  bool outlier = false;  ///< one object observation 20 px off
  unsigned seed = 3;
};

void render_dot(cv::Mat& image, const Eigen::Vector2d& uv) {
  for (int v = static_cast<int>(uv.y()) - 3; v <= static_cast<int>(uv.y()) + 4; ++v) {
    for (int u = static_cast<int>(uv.x()) - 3; u <= static_cast<int>(uv.x()) + 4; ++u) {
      if (u < 0 || v < 0 || u >= image.cols || v >= image.rows) continue;
      const double r2 = (Eigen::Vector2d(u, v) - uv).squaredNorm();
      const double value = 255.0 * std::exp(-r2 / 2.0);
      auto& px = image.at<uint8_t>(v, u);
      px = static_cast<uint8_t>(std::max<double>(px, std::lround(value)));
    }
  }
}

// Fills `scene` (which must be fresh): truth, keyframes, map points and the object map with
// perturbed keyframe poses (0.3 m, 3 deg), points (0.1 m) and detections (0.1 m, 1 deg).
void build(Scene& s, const SceneOptions& opt) {
  const PinholeCamera cam = scene_camera();
  static const OrbExtractor extractor(scene_orb());
  std::mt19937 rng(opt.seed);
  std::normal_distribution<double> noise(0.0, 1.0);
  std::uniform_real_distribution<double> unit(0.0, 1.0);

  // The car: 4 m long (x), 1.5 m high (y, down), 1.8 m wide (z); 9 m ahead, 2.5 m right of
  // the camera path and 0.6 m below it, heading 20 degrees left of world z so that its rear
  // and its left side both face the camera; 1.2 m and -2.9 degrees of yaw per keyframe in its
  // own frame, while the camera moves 1 m along z.
  Eigen::Matrix3d R0;
  R0.col(0) = Eigen::Vector3d::UnitZ();
  R0.col(1) = Eigen::Vector3d::UnitY();
  R0.col(2) = -Eigen::Vector3d::UnitX();
  const double heading = -0.35;  // about world y
  Eigen::Matrix3d R_heading;
  R_heading << std::cos(heading), 0.0, std::sin(heading), 0.0, 1.0, 0.0, -std::sin(heading), 0.0,
      std::cos(heading);
  const SE3 T_wo0(R_heading * R0, Eigen::Vector3d(2.5, 0.6, 9.0));
  SE3::Tangent step;
  step << 1.2, 0.0, 0.0, 0.0, -0.05, 0.0;
  for (int k = 0; k < kKeyframes; ++k) {
    s.T_cw.push_back(SE3(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0.0, 0.0, -1.0 * k)));
    s.T_wo.push_back(T_wo0 * SE3::exp(step * static_cast<double>(k)));
  }
  // 30 points on the rear face (x = -2) and 30 on the side facing the camera (z = +0.9).
  for (int a = 0; a < 5; ++a) {
    for (int b = 0; b < 6; ++b) {
      s.p_o.emplace_back(-2.0, -0.7 + 0.35 * a + 0.05 * (unit(rng) - 0.5),
                         -0.8 + 0.32 * b + 0.05 * (unit(rng) - 0.5));
    }
  }
  for (int a = 0; a < 8; ++a) {
    for (int b = 0; b < 4; ++b) {
      if (s.p_o.size() < 60) s.p_o.emplace_back(-1.8 + 0.5 * a, -0.6 + 0.4 * b, 0.9);
    }
  }
  for (int j = 0; j < 120; ++j) {
    s.p_w.emplace_back(-15.0 + 30.0 * unit(rng), -5.0 + 8.0 * unit(rng), 25.0 + 25.0 * unit(rng));
  }
  s.point_ids.assign(s.p_o.size(), -1);

  ObjectState& object = s.objects.add_object(kTrack, 2);
  object.dims = Eigen::Vector3d(1.5, 1.8, 4.0);
  std::vector<std::shared_ptr<MapPoint>> map_points(s.p_w.size());
  for (int k = 0; k < kKeyframes; ++k) {
    // Dots: background j >= 0 as j, object j as -(j + 1); noisy pixels.
    std::vector<std::pair<int, Eigen::Vector2d>> dots;
    auto add_dot = [&](int tag, const Eigen::Vector3d& p_c) {
      if (p_c.z() < 1.0) return;
      const Eigen::Vector2d uv = cam.project(p_c) + Eigen::Vector2d(noise(rng), noise(rng));
      if (uv.x() < 25 || uv.y() < 25 || uv.x() > cam.width() - 26 || uv.y() > cam.height() - 26)
        return;
      dots.emplace_back(tag, uv);
    };
    for (size_t j = 0; j < s.p_w.size(); ++j) add_dot(static_cast<int>(j), s.T_cw[k] * s.p_w[j]);
    for (size_t j = 0; j < s.p_o.size(); ++j) {
      Eigen::Vector3d p_c = s.T_cw[k] * (s.T_wo[k] * s.p_o[j]);
      add_dot(-static_cast<int>(j) - 1, p_c);
    }
    // With an outlier: the first object dot of keyframe 3 that stays clear of the others is
    // moved 20 px.
    int outlier_tag = 0;
    if (opt.outlier && k == 3) {
      auto clear = [&](const Eigen::Vector2d& uv, size_t self) {
        for (size_t b = 0; b < dots.size(); ++b) {
          if (b != self && (dots[b].second - uv).norm() < 7.0) return false;
        }
        return true;
      };
      for (size_t a = 0; a < dots.size() && outlier_tag == 0; ++a) {
        const Eigen::Vector2d moved = dots[a].second + Eigen::Vector2d(20.0, 0.0);
        if (dots[a].first < 0 && s.point_ids[-dots[a].first - 1] >= 0 &&
            clear(dots[a].second, a) && clear(moved, a) && moved.x() < cam.width() - 26) {
          dots[a].second = moved;
          outlier_tag = dots[a].first;
        }
      }
    }
    // Dots closer than 9 px to another are dropped (their keypoints would be ambiguous).
    std::vector<std::pair<int, Eigen::Vector2d>> kept;
    for (size_t a = 0; a < dots.size(); ++a) {
      bool alone = true;
      for (size_t b = 0; b < dots.size() && alone; ++b) {
        alone = a == b || (dots[a].second - dots[b].second).norm() >= 7.0;
      }
      if (alone) kept.push_back(dots[a]);
    }
    cv::Mat image(cam.height(), cam.width(), CV_8UC1, cv::Scalar(0));
    for (const auto& [tag, uv] : kept) render_dot(image, uv);
    // Depth at the background dots (the background residuals are then RGB-D's, which fix the
    // scale); none on the object (e_fg is monocular).
    cv::Mat depth(cam.height(), cam.width(), CV_32FC1, cv::Scalar(0.0f));
    for (const auto& [tag, uv] : kept) {
      if (tag < 0) continue;
      const float z = static_cast<float>((s.T_cw[k] * s.p_w[tag]).z());
      const cv::Rect r(static_cast<int>(uv.x()) - 2, static_cast<int>(uv.y()) - 2, 6, 6);
      depth(r & cv::Rect(0, 0, depth.cols, depth.rows)) = z;
    }
    Frame f(k, 0.1 * k, image, depth, extractor, cam, 0.1, 80.0);
    f.set_T_cw(s.T_cw[k]);
    // Each dot's keypoint: the nearest one of level 0 within 1.5 px.
    std::vector<std::pair<int, int>> tag_index;
    for (const auto& [tag, uv] : kept) {
      int best = -1;
      double best_d = 1.5;
      for (int i = 0; i < f.size(); ++i) {
        if (f.octave(i) != 0) continue;
        const double d = (f.uv(i) - uv).norm();
        if (d < best_d) {
          best_d = d;
          best = i;
        }
      }
      if (best < 0) continue;
      tag_index.emplace_back(tag, best);
      if (tag < 0) f.set_label(best, kTrack);
    }
    auto kf = s.map.add_keyframe(f);
    s.kfs.push_back(kf);
    for (const auto& [tag, index] : tag_index) {
      if (tag >= 0) {
        auto& mp = map_points[tag];
        if (!mp) {
          mp = s.map.add_point(s.p_w[tag], *kf, index);
        } else {
          s.map.add_observation(mp, *kf, index);
        }
        continue;
      }
      const int j = -tag - 1;
      if (s.point_ids[j] < 0) {
        const Eigen::Vector3d p = s.p_o[j] + 0.1 * Eigen::Vector3d(noise(rng), noise(rng),
                                                                   noise(rng)).normalized();
        s.point_ids[j] = s.objects.add_point(object, p, kf->frame().descriptor(index), kf->id(),
                                             index)->id;
      } else {
        object.points.at(s.point_ids[j])->observations[kf->id()] = index;
      }
      if (tag == outlier_tag) {
        s.outlier_point = s.point_ids[j];
        s.outlier_kf = kf->id();
      }
    }
    object.keyframe_poses[kf->id()] = s.T_wo[k] * random_motion(rng, 0.3, 3.0 * kPi / 180.0);
    object.keyframe_detections[kf->id()] =
        s.T_wo[k] * SE3::exp(gaussian_motion(rng, 0.1, 1.0 * kPi / 180.0));
    s.objects.set_keyframe_objects(kf->id(), {kTrack});
  }
  for (auto& mp : map_points) {
    if (mp) s.map.update_point(*mp);
  }
  for (auto& kf : s.kfs) s.map.update_covisibility(*kf);
  object.frame_id = s.kfs.back()->frame_id();
  object.T_wo = object.keyframe_poses.at(s.kfs.back()->id());
  object.has_pose = true;
  object.source = ObjectPoseSource::kDetection;
}

struct MotionError {
  double translation = 0.0;  ///< mean over consecutive pairs, metres
  double rotation_deg = 0.0;
};

// Error of the object's relative motions T_k^-1 T_k+1 (its own frame) over keyframes 1..5
// (those in the BA), against the truth.
MotionError motion_error(const Scene& s) {
  const ObjectState& o = *s.objects.find(kTrack);
  MotionError e;
  int n = 0;
  for (int k = 1; k + 1 < kKeyframes; ++k) {
    const SE3 est =
        o.keyframe_poses.at(s.kfs[k]->id()).inverse() * o.keyframe_poses.at(s.kfs[k + 1]->id());
    const SE3 truth = s.T_wo[k].inverse() * s.T_wo[k + 1];
    const SE3 d = truth.inverse() * est;
    e.translation += d.translation().norm();
    e.rotation_deg += d.log().tail<3>().norm() * 180.0 / kPi;
    ++n;
  }
  e.translation /= n;
  e.rotation_deg /= n;
  return e;
}

// Mean position error of the object's keyframe poses 1..5, metres.
double position_error(const Scene& s) {
  const ObjectState& o = *s.objects.find(kTrack);
  double sum = 0.0;
  for (int k = 1; k < kKeyframes; ++k) {
    sum += (o.keyframe_poses.at(s.kfs[k]->id()).translation() - s.T_wo[k].translation()).norm();
  }
  return sum / (kKeyframes - 1);
}

// Total e_fg cost (sum of squared weighted residuals) of every observation of the object.
double total_fg_cost(const Scene& s) {
  const ObjectState& o = *s.objects.find(kTrack);
  double cost = 0.0;
  for (const auto& [pid, p] : o.points) {
    for (const auto& [kf_id, index] : p->observations) {
      const auto& f = s.map.keyframe(kf_id)->frame();
      ObjectReprojectionError e(scene_camera(), f.uv(index), std::sqrt(f.inv_sigma2(index)));
      double cam[7], pose[7];
      SE3Manifold::to_params(f.T_cw(), cam);
      SE3Manifold::to_params(o.keyframe_poses.at(kf_id), pose);
      const double* params[3] = {cam, pose, p->p_o.data()};
      double r[2];
      EXPECT_TRUE(e.Evaluate(params, r, nullptr));
      cost += r[0] * r[0] + r[1] * r[1];
    }
  }
  return cost;
}

TEST(ObjectBa, SceneHasTheObservationsItNeeds) {
  Scene s;
  build(s, {});
  const ObjectState& o = *s.objects.find(kTrack);
  int observations = 0;
  for (const auto& [pid, p] : o.points) observations += static_cast<int>(p->observations.size());
  // Measured (seed 3): 60 points, 268 of their observations in keyframes 1-5.
  EXPECT_GE(o.points.size(), 50u);
  EXPECT_GE(observations, 250);
  EXPECT_GE(s.map.num_points(), 80);
  // The keypoints are the noisy projections: about 1.4 px (2D, sigma 1) from the truth.
  double sum = 0.0;
  int n = 0;
  for (const auto& [pid, p] : o.points) {
    int j = 0;
    while (s.point_ids[j] != pid) ++j;
    for (const auto& [kf_id, index] : p->observations) {
      const Eigen::Vector2d uv = scene_camera().project(
          s.T_cw[kf_id] * (s.T_wo[kf_id] * s.p_o[j]));
      sum += (s.map.keyframe(kf_id)->frame().uv(index) - uv).norm();
      ++n;
    }
  }
  EXPECT_LT(sum / n, 2.0);
}

TEST(ObjectBa, RefinesTheObjectMotion) {
  Scene s;
  build(s, {});
  const MotionError before = motion_error(s);
  const double position_before = position_error(s);
  LocalMapper mapper(scene_config(), s.map, &s.objects);
  mapper.local_bundle_adjustment(*s.kfs.back());
  const LocalMappingStats& st = mapper.last_stats();
  const MotionError after = motion_error(s);
  const double position_after = position_error(s);
  // F' = keyframes 1..5 (object_ba_max_keyframes = 5): one object, five poses.
  EXPECT_EQ(st.object_ba_objects, 1);
  EXPECT_EQ(st.object_ba_object_poses, 5);
  EXPECT_GE(st.object_ba_points, 50);
  // About 5 % of the observations pass chi2 5.991 by chance (95 % of 2-dof noise).
  EXPECT_LE(st.object_ba_outliers, 0.08 * st.object_ba_observations);
  // Measured (seed 3): motion 0.42 m / 3.2 deg before, 0.079 m / 0.46 deg after; positions
  // 0.30 m before, 0.077 m after (the gauge from the detections, 0.1 m noise). Seeds 1-8:
  // after 0.036-0.087 m / 0.28-0.51 deg, positions 0.077-0.13 m.
  EXPECT_GT(before.translation, 0.25);
  EXPECT_LT(after.translation, 0.3 * before.translation);
  EXPECT_LT(after.rotation_deg, 0.3 * before.rotation_deg);
  EXPECT_LT(position_after, 0.6 * position_before);
  // The current pose is the optimised keyframe pose.
  const ObjectState& o = *s.objects.find(kTrack);
  EXPECT_EQ(o.source, ObjectPoseSource::kOptimized);
  EXPECT_LT((o.T_wo.translation() - o.keyframe_poses.at(s.kfs.back()->id()).translation()).norm(),
            1e-12);
}

TEST(ObjectBa, GaugeStepZeroesTheMeanDetectionOffsetAndKeepsTheCost) {
  Scene s;
  build(s, {});
  LocalMapper mapper(scene_config(), s.map, &s.objects);
  mapper.local_bundle_adjustment(*s.kfs.back());
  ObjectState& o = *s.objects.find(kTrack);
  // Move the gauge away, then back: the cost stays, the mean offset returns to zero.
  const double cost0 = total_fg_cost(s);
  std::mt19937 rng(11);
  apply_object_gauge(o, random_motion(rng, 0.5, 0.2));
  const double cost1 = total_fg_cost(s);
  const SE3 G = object_detection_gauge(o.keyframe_poses, o.keyframe_detections);
  EXPECT_GT(G.translation().norm(), 0.1);
  apply_object_gauge(o, G);
  const double cost2 = total_fg_cost(s);
  EXPECT_NEAR(cost1, cost0, 1e-9 * cost0);
  EXPECT_NEAR(cost2, cost0, 1e-9 * cost0);
  Eigen::Vector3d mean_t = Eigen::Vector3d::Zero();
  double yaw_sin = 0.0;
  for (const auto& [kf_id, T_det] : o.keyframe_detections) {
    const SE3 D = o.keyframe_poses.at(kf_id).inverse() * T_det;
    mean_t += D.translation() / static_cast<double>(o.keyframe_detections.size());
    yaw_sin += D.rotation()(0, 2) - D.rotation()(2, 0);
  }
  EXPECT_LT(mean_t.norm(), 1e-9);
  EXPECT_LT(std::abs(yaw_sin), 1e-9);
  // A pure yaw about the object's y axis: the object stays upright.
  EXPECT_LT(std::abs(G.log().tail<3>().x()) + std::abs(G.log().tail<3>().z()), 1e-12);
}

TEST(ObjectBa, ErasesAnOutlierObservation) {
  Scene s;
  build(s, {true, 3});
  ASSERT_GE(s.outlier_point, 0);
  const ObjectState& o = *s.objects.find(kTrack);
  ASSERT_TRUE(o.points.at(s.outlier_point)->observations.count(s.outlier_kf));
  LocalMapper mapper(scene_config(), s.map, &s.objects);
  mapper.local_bundle_adjustment(*s.kfs.back());
  const auto it = o.points.find(s.outlier_point);
  ASSERT_NE(it, o.points.end());
  EXPECT_EQ(it->second->observations.count(s.outlier_kf), 0u);
  EXPECT_GE(mapper.last_stats().object_ba_outliers, 1);
  EXPECT_LE(mapper.last_stats().object_ba_outliers,
            1 + 0.08 * mapper.last_stats().object_ba_observations);
}

TEST(ObjectBa, DetectionPriorKeepsPosesWithinItsReach) {
  // Mean offset of the keyframe poses 1..5 from their detections, and their motion error,
  // for a tight, a medium and the default prior.
  std::vector<double> offsets, motions;
  for (const double sigma : {0.005, 0.05, 1.0}) {
    Scene s;
    build(s, {});
    Config config = scene_config();
    config.object_ba_detection_prior = true;
    config.object_prior_sigma_translation = sigma;
    config.object_prior_sigma_rotation = sigma / 5.0;
    LocalMapper mapper(config, s.map, &s.objects);
    mapper.local_bundle_adjustment(*s.kfs.back());
    EXPECT_EQ(mapper.last_stats().object_ba_object_poses, 5);
    const ObjectState& o = *s.objects.find(kTrack);
    double offset = 0.0;
    for (int k = 1; k < kKeyframes; ++k) {
      const long id = s.kfs[k]->id();
      offset += (o.keyframe_detections.at(id).inverse() * o.keyframe_poses.at(id))
                    .translation()
                    .norm() /
                (kKeyframes - 1);
    }
    offsets.push_back(offset);
    motions.push_back(motion_error(s).translation);
  }
  // Measured (seed 3): offsets 0.007 / 0.117 / 0.143 m, motion errors 0.18 / 0.054 / 0.054 m
  // (held at detections 0.1 m off, the motion is as noisy as they are).
  EXPECT_LT(offsets[0], 0.02);
  EXPECT_LT(offsets[0], offsets[1]);
  EXPECT_LT(offsets[1], offsets[2] + 1e-3);
  EXPECT_LT(motions[2], 0.15);
}

TEST(ObjectBa, SmoothnessPriorKeepsTheMotion) {
  Scene s;
  build(s, {});
  Config config = scene_config();
  config.object_ba_smoothness_prior = true;
  LocalMapper mapper(config, s.map, &s.objects);
  mapper.local_bundle_adjustment(*s.kfs.back());
  // Measured (seed 3): 0.076 m (0.079 m without the prior, whose sigma 0.2 m is loose).
  EXPECT_LT(motion_error(s).translation, 0.1);
}

// Camera poses and background points after the local BA of the last keyframe.
struct Background {
  std::vector<SE3> T_cw;
  std::vector<Eigen::Vector3d> p_w;
};

Background background_after(const Config& config, bool with_objects) {
  Scene s;
  build(s, {});
  LocalMapper mapper(config, s.map, with_objects ? &s.objects : nullptr);
  // The cameras start 2 cm off the truth, so the background part has something to do.
  std::mt19937 rng(5);
  for (size_t k = 1; k < s.kfs.size(); ++k) {
    s.kfs[k]->set_T_cw(random_motion(rng, 0.02, 0.002) * s.kfs[k]->T_cw());
  }
  mapper.local_bundle_adjustment(*s.kfs.back());
  Background b;
  for (const auto& kf : s.kfs) b.T_cw.push_back(kf->T_cw());
  for (const auto& [id, mp] : s.map.points()) b.p_w.push_back(mp->p_w());
  return b;
}

TEST(ObjectBa, BackgroundIsUnchangedWithoutObjects) {
  // The solutions are compared, so both solves run to Ceres' own tolerance rather than
  // stopping early at different iterations.
  Config on = scene_config();
  on.ba_function_tolerance = 1e-6;
  Config off = on;
  off.object_ba = false;
  const Background none = background_after(on, false);
  const Background disabled = background_after(off, true);
  const Background with = background_after(on, true);
  ASSERT_EQ(none.T_cw.size(), with.T_cw.size());
  ASSERT_EQ(none.p_w.size(), with.p_w.size());
  double max_camera = 0.0, max_point = 0.0;
  for (size_t k = 0; k < none.T_cw.size(); ++k) {
    EXPECT_EQ(none.T_cw[k].matrix(), disabled.T_cw[k].matrix());
    max_camera = std::max(max_camera,
                          (none.T_cw[k].inverse().translation() -
                           with.T_cw[k].inverse().translation()).norm());
  }
  for (size_t j = 0; j < none.p_w.size(); ++j) {
    EXPECT_EQ(none.p_w[j], disabled.p_w[j]);
    // Relative to the point's distance from the last camera (far points move most).
    const double range = (none.p_w[j] - none.T_cw.back().inverse().translation()).norm();
    max_point = std::max(max_point, (none.p_w[j] - with.p_w[j]).norm() / range);
  }
  // e_fg only sees T_cw T_wo of each keyframe, whose T_wo is free or held relative to the
  // camera: the object part leaves the cameras where the background puts them, but for the
  // solver's path (a few iterations from a common start). Measured over seeds 1-8: cameras
  // within 0.17 mm, points within 1e-3 of their range.
  EXPECT_LT(max_camera, 1e-3);
  EXPECT_LT(max_point, 3e-3);
}

TEST(ObjectBa, CulledKeyframesLeaveTheObjectMap) {
  // Five identical keyframes seeing the same 30 points: the mapper culls keyframes 1 and 2
  // (as in test_map.cc); the object's poses and point observations there go with them.
  cv::Mat noise(480, 640, CV_8UC1);
  cv::RNG cv_rng(7);
  cv_rng.fill(noise, cv::RNG::UNIFORM, 0, 256);
  cv::Mat image;
  cv::GaussianBlur(noise, image, cv::Size(5, 5), 1.5);
  const PinholeCamera cam(400.0, 400.0, 319.5, 239.5, 640, 480);
  static const OrbExtractor extractor(OrbConfig{500, 1.2, 8, 20, 7});
  Frame f(0, 0.0, image, cv::Mat(), extractor, cam, 0.1, 80.0);
  Map map;
  ObjectMap objects;
  Config config;
  config.camera = cam;
  config.mode = Mode::kMono;  // culling without the close-depth rule
  LocalMapper mapper(config, map, &objects);
  std::vector<std::shared_ptr<KeyFrame>> kfs{map.add_keyframe(f)};
  for (int i = 0; i < 30; ++i) {
    map.add_point(kfs[0]->frame().camera().unproject(kfs[0]->frame().uv(i), 6.0), *kfs[0], i);
  }
  for (int i = 0; i < 30; ++i) f.set_map_point(i, kfs[0]->frame().map_point(i));
  ObjectState& object = objects.add_object(kTrack, 2);
  for (int k = 1; k < 5; ++k) {
    kfs.push_back(map.add_keyframe(f));
    for (int i = 0; i < 30; ++i) map.add_observation(f.map_point(i), *kfs[k], i);
  }
  auto point = objects.add_point(object, Eigen::Vector3d(0.0, 0.0, 1.0), f.descriptor(40), 1, 40);
  point->observations[2] = 40;
  for (const auto& kf : kfs) {
    object.keyframe_poses[kf->id()] = SE3();
    objects.set_keyframe_objects(kf->id(), {kTrack});
  }
  for (int k = 0; k < 4; ++k) map.update_covisibility(*kfs[k]);
  mapper.process(kfs[4]);
  ASSERT_EQ(mapper.last_stats().culled_keyframes, 2);
  EXPECT_EQ(object.keyframe_poses.count(1), 0u);
  EXPECT_EQ(object.keyframe_poses.count(2), 0u);
  EXPECT_EQ(object.keyframe_poses.count(3), 1u);
  EXPECT_TRUE(objects.objects_of(1).empty());
  EXPECT_TRUE(point->bad);  // observed only in the culled keyframes
}

}  // namespace
}  // namespace motslam

namespace motslam {
namespace {

TEST(ObjectBa, SimilarityGaugeKeepsTheCostAndRecoversTheScaleFromTheDetections) {
  Scene s;
  build(s, {});
  LocalMapper mapper(scene_config(), s.map, &s.objects);
  mapper.local_bundle_adjustment(*s.kfs.back());
  ObjectState& o = *s.objects.find(kTrack);
  // Scaling about each keyframe's camera and sliding: e_fg does not see it.
  const double cost0 = total_fg_cost(s);
  std::mt19937 rng(5);
  ObjectGauge wrong;
  wrong.G = random_motion(rng, 0.5, 0.2);
  wrong.scale = 1.12;
  apply_object_gauge(o, s.map, wrong);
  EXPECT_NEAR(total_fg_cost(s), cost0, 1e-9 * cost0);

  // A parked car passed by the camera (12 m ahead at the first keyframe, 7 m at the last): its
  // range changes, so detections tell the scale. Poses at the truth, then scaled 12 % long (a
  // depth map 12 % long at the lift) and slid; detections with 0.1 m noise.
  ObjectState parked;
  const SE3 T_wo(Eigen::Matrix3d::Identity(), Eigen::Vector3d(2.5, 0.6, 12.0));
  for (const auto& kf : s.kfs) {
    parked.keyframe_poses[kf->id()] = T_wo;
    parked.keyframe_detections[kf->id()] =
        T_wo * SE3::exp(gaussian_motion(rng, 0.1, 1.0 * kPi / 180.0));
  }
  auto error = [&](const ObjectState& x) {
    double sum = 0.0;
    for (const auto& [id, T] : x.keyframe_poses) sum += (T.translation() - T_wo.translation()).norm();
    return sum / static_cast<double>(x.keyframe_poses.size());
  };
  apply_object_gauge(parked, s.map, wrong);
  // Measured: the fit gives scale 0.912 (1 / 1.12 = 0.893) and leaves 0.065 m; the rigid
  // gauge alone leaves 0.20 m.
  EXPECT_GT(error(parked), 1.0);
  ObjectState rigid = parked;
  // Detections 1 % of the range off, the scale prior 10 %: ridge (0.01 / 0.1)^2.
  const ObjectGauge fit = object_similarity_gauge(s.map, parked.keyframe_poses,
                                                  parked.keyframe_detections, 0.01);
  EXPECT_NEAR(fit.scale, 1.0 / 1.12, 0.02);
  apply_object_gauge(parked, s.map, fit);
  EXPECT_LT(error(parked), 0.12);
  apply_object_gauge(rigid, object_detection_gauge(rigid.keyframe_poses, rigid.keyframe_detections));
  EXPECT_GT(error(rigid), 2.0 * error(parked));
}

}  // namespace
}  // namespace motslam
