#include "motslam/objects/world3d_tracker.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "motslam/geometry/box3d.h"
#include "motslam/objects/giou3d.h"
#include "motslam/objects/hungarian.h"
#include "track_lifecycle.h"

namespace motslam {

namespace {

constexpr double kForbidden = std::numeric_limits<double>::infinity();
// A fed-back velocity (m per frame) is trusted as much as a measured box's centre (R = I): at
// 0.01, a frame's process noise, it overrode the filter's own velocity and lost 1.6 points of
// 3D MOTA on the real replays (docs/experiments.md, "State feedback into the world3d filters").
constexpr double kVelocityVariance = 1.0;

[[noreturn]] void fail(const std::string& field, const std::string& message) {
  throw std::invalid_argument(field + ": expected " + message);
}

// The Hungarian assignment of the `rows` detections to the `cols` tracks on cost(d, k)
// (+inf: forbidden); matched pairs are written into det_track / track_det.
template <typename Cost>
void assign(const std::vector<int>& rows, const std::vector<int>& cols, Cost cost,
            std::vector<int>& det_track, std::vector<int>& track_det) {
  if (rows.empty() || cols.empty()) return;
  Eigen::MatrixXd c(rows.size(), cols.size());
  for (size_t i = 0; i < rows.size(); ++i) {
    for (size_t j = 0; j < cols.size(); ++j) c(i, j) = cost(rows[i], cols[j]);
  }
  const Assignment a = linear_assignment(c);
  for (int p = 0; p < a.size(); ++p) {
    const int d = rows[a.rows[p]], k = cols[a.cols[p]];
    det_track[d] = k;
    track_det[k] = d;
  }
}

}  // namespace

void World3dOptions::validate() const {
  if (!(giou_threshold >= -1.0 && giou_threshold <= 1.0)) {
    fail("giou_threshold", "a value in [-1, 1], got " + std::to_string(giou_threshold));
  }
  if (!(iou_threshold >= 0.0 && iou_threshold <= 1.0)) {
    fail("iou_threshold", "a value in [0, 1], got " + std::to_string(iou_threshold));
  }
  if (!(high_score >= 0.0 && high_score <= 1.0)) {
    fail("high_score", "a value in [0, 1], got " + std::to_string(high_score));
  }
  if (!(low_score >= 0.0 && low_score <= 1.0)) {
    fail("low_score", "a value in [0, 1], got " + std::to_string(low_score));
  }
  if (!(max_distance > 0.0)) {
    fail("max_distance", "a value > 0 (m), got " + std::to_string(max_distance));
  }
  if (max_age < 0) fail("max_age", ">= 0, got " + std::to_string(max_age));
  if (min_hits < 0) fail("min_hits", ">= 0, got " + std::to_string(min_hits));
}

Eigen::Matrix<double, 7, 1> world_box(const Eigen::Matrix<double, 7, 1>& box_c, const SE3& T_wc) {
  const Box3d b = Box3d::from_vector(box_c);
  return world_box_of_pose(T_wc * b.pose(), b.dims());
}

Eigen::Matrix<double, 7, 1> world_box_of_pose(const SE3& T_wo, const Eigen::Vector3d& dims_hwl) {
  const Eigen::Matrix3d R = T_wo.rotation();
  Eigen::Matrix<double, 7, 1> v;
  v << T_wo.translation(), wrap_angle(std::atan2(-R(2, 0), R(0, 0))), dims_hwl(2), dims_hwl(1),
      dims_hwl(0);
  return v;
}

World3dTracker::World3dTracker(const World3dOptions& options) : options_(options) {
  options_.validate();
}

void World3dTracker::reset() {
  entries_.clear();
  frame_count_ = 0;
  next_id_ = 1;
}

std::vector<Track> World3dTracker::tracks() const {
  std::vector<Track> out;
  out.reserve(entries_.size());
  for (const Entry& e : entries_) out.push_back(e.track);
  return out;
}

std::optional<Eigen::Matrix<double, 7, 1>> World3dTracker::world_box_of(int track_id) const {
  for (const Entry& e : entries_) {
    if (e.track.track_id == track_id && e.filter3d) return e.filter3d->box();
  }
  return std::nullopt;
}

void World3dTracker::forget_world() {
  for (Entry& e : entries_) {
    e.filter3d.reset();
    e.pending.reset();
  }
}

void World3dTracker::fuse(const SE3& T_wc, const std::map<int, World3dStateEstimate>& states) {
  for (Entry& e : entries_) {
    const auto it = states.find(e.track.track_id);
    const World3dStateEstimate* state = it == states.end() ? nullptr : &it->second;
    if (!state && !e.pending) continue;
    const Box3dKalmanFilter::Measurement z = e.pending ? world_box(*e.pending, T_wc) : state->box;
    if (e.filter3d) {
      e.filter3d->update(z);
    } else {
      e.filter3d.emplace(z);
    }
    if (state && state->velocity) e.filter3d->update_velocity(*state->velocity, kVelocityVariance);
    e.pending.reset();
  }
}

std::vector<Track> World3dTracker::update(const World3dDetections& d, const SE3& T_wc) {
  const int n = static_cast<int>(d.boxes.rows());
  if (d.scores.size() != n) {
    fail("scores", std::to_string(n) + " entries (one per box), got " +
                       std::to_string(d.scores.size()));
  }
  if (d.labels.size() != n) {
    fail("labels", std::to_string(n) + " entries (one per box), got " +
                       std::to_string(d.labels.size()));
  }
  if (d.boxes3d.rows() != n) {
    fail("boxes3d", std::to_string(n) + " rows (one per box), got " +
                        std::to_string(d.boxes3d.rows()));
  }
  std::vector<char> has3d(n, 0);
  for (int i = 0; i < n; ++i) {
    const auto b = d.boxes.row(i);
    if (!b.allFinite() || !(b(2) > b(0)) || !(b(3) > b(1))) {
      fail("boxes", "finite boxes x1 y1 x2 y2 with x2 > x1 and y2 > y1, got row " +
                        std::to_string(i));
    }
    if (!std::isfinite(d.scores(i))) fail("scores", "finite values, got entry " + std::to_string(i));
    const auto b3 = d.boxes3d.row(i);
    if (b3.allFinite()) {
      if (!(b3(3) > 0.0 && b3(4) > 0.0 && b3(5) > 0.0)) {
        fail("boxes3d", "positive h, w, l, got row " + std::to_string(i));
      }
      has3d[i] = 1;
    } else if (!b3.array().isNaN().all()) {
      fail("boxes3d", "rows all finite or all NaN, got row " + std::to_string(i));
    }
  }

  ++frame_count_;
  // 1. Predict.
  for (Entry& e : entries_) {
    e.filter.predict();
    if (e.filter3d) e.filter3d->predict();
    e.pending.reset();
    coast(e.track, e.filter.box());
  }
  entries_.erase(std::remove_if(entries_.begin(), entries_.end(),
                                [](const Entry& e) { return !e.track.box.allFinite(); }),
                 entries_.end());

  // 2. The detections' world boxes and score classes.
  const int m = static_cast<int>(entries_.size());
  std::vector<OrientedBox> det_w(n);
  std::vector<int> high3d, high2d, low3d, low2d;
  for (int i = 0; i < n; ++i) {
    if (d.scores(i) < options_.low_score && d.scores(i) < options_.high_score) continue;
    const bool high = d.scores(i) >= options_.high_score;
    if (has3d[i]) {
      det_w[i] = OrientedBox::from_vector(world_box(d.boxes3d.row(i).transpose(), T_wc));
      (high ? high3d : low3d).push_back(i);
    } else {
      (high ? high2d : low2d).push_back(i);
    }
  }
  std::vector<OrientedBox> trk_w(m);
  std::vector<int> trk3d, all_trk(m);
  for (int k = 0; k < m; ++k) {
    all_trk[k] = k;
    if (entries_[k].filter3d) {
      trk_w[k] = OrientedBox::from_vector(entries_[k].filter3d->box());
      trk3d.push_back(k);
    }
  }
  std::vector<int> det_track(n, -1), track_det(m, -1);
  auto label_ok = [&](int i, int k) {
    return !options_.class_aware || d.labels(i) == entries_[k].track.label;
  };
  auto cost3d = [&](int i, int k) {
    if (!label_ok(i, k)) return kForbidden;
    if ((det_w[i].centre - trk_w[k].centre).norm() > options_.max_distance) return kForbidden;
    const double g = giou_3d(det_w[i], trk_w[k]);
    return g < options_.giou_threshold ? kForbidden : 1.0 - g;
  };
  auto cost2d = [&](int i, int k) {
    if (!label_ok(i, k) || (has3d[i] && entries_[k].filter3d)) return kForbidden;
    const double iou = box_iou(d.boxes.row(i).transpose(), entries_[k].track.box);
    return iou < options_.iou_threshold ? kForbidden : 1.0 - iou;
  };
  auto unmatched_dets = [&](const std::vector<int>& a, const std::vector<int>& b) {
    std::vector<int> out;
    for (int i : a) {
      if (det_track[i] < 0) out.push_back(i);
    }
    for (int i : b) {
      if (det_track[i] < 0) out.push_back(i);
    }
    std::sort(out.begin(), out.end());
    return out;
  };
  auto unmatched_tracks = [&](const std::vector<int>& ks) {
    std::vector<int> out;
    for (int k : ks) {
      if (track_det[k] < 0) out.push_back(k);
    }
    return out;
  };
  // 3-5. The three stages.
  assign(high3d, trk3d, cost3d, det_track, track_det);
  assign(unmatched_dets(high3d, high2d), unmatched_tracks(all_trk), cost2d, det_track, track_det);
  assign(low3d, unmatched_tracks(trk3d), cost3d, det_track, track_det);
  assign(unmatched_dets(low3d, low2d), unmatched_tracks(all_trk), cost2d, det_track, track_det);

  // 6. Updates and births.
  for (int k = 0; k < m; ++k) {
    const int i = track_det[k];
    if (i < 0) continue;
    Entry& e = entries_[k];
    const Eigen::Vector4d db = d.boxes.row(i).transpose();
    // A pair the 3D stages made may disagree in the image (a 2D filter that coasted, or was
    // born from a 3D-only box): its 2D state restarts at the detection, as SORT's new track.
    if (box_iou(db, e.track.box) < options_.iou_threshold) {
      e.filter = BoxKalmanFilter(db);
    } else {
      e.filter.update(db);
    }
    if (has3d[i]) e.pending = d.boxes3d.row(i).transpose();
    Track& t = e.track;
    t.hits += 1;
    t.hit_streak += 1;
    t.time_since_update = 0;
    t.score = d.scores(i);
    t.detection_index = i;
    t.box = e.filter.box();
  }
  for (int i = 0; i < n; ++i) {
    if (det_track[i] >= 0 || d.scores(i) < options_.high_score) continue;
    Entry e{Track{}, BoxKalmanFilter(d.boxes.row(i).transpose()), std::nullopt, false,
            std::nullopt};
    if (has3d[i]) e.pending = d.boxes3d.row(i).transpose();
    e.track = born_track(next_id_, i, d.labels(i), d.scores(i), e.filter.box());
    entries_.push_back(std::move(e));
  }

  // 7. Confirmation; erase the long unseen.
  confirm_and_erase(entries_, frame_count_, options_.min_hits, options_.max_age,
                    options_.persistent_confirmation);
  return tracks();
}

}  // namespace motslam
