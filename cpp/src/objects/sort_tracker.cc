#include "motslam/objects/sort_tracker.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "motslam/objects/hungarian.h"
#include "track_lifecycle.h"

namespace motslam {

void SortConfig::validate() const {
  if (!(iou_threshold >= 0.0 && iou_threshold <= 1.0)) {
    throw std::invalid_argument("iou_threshold: expected a value in [0, 1], got " +
                                std::to_string(iou_threshold));
  }
  if (max_age < 0) {
    throw std::invalid_argument("max_age: expected >= 0, got " + std::to_string(max_age));
  }
  if (min_hits < 0) {
    throw std::invalid_argument("min_hits: expected >= 0, got " + std::to_string(min_hits));
  }
}

double box_iou(const Eigen::Vector4d& a, const Eigen::Vector4d& b) {
  const double w = std::max(0.0, std::min(a(2), b(2)) - std::max(a(0), b(0)));
  const double h = std::max(0.0, std::min(a(3), b(3)) - std::max(a(1), b(1)));
  const double inter = w * h;
  const double uni = (a(2) - a(0)) * (a(3) - a(1)) + (b(2) - b(0)) * (b(3) - b(1)) - inter;
  return uni > 0.0 ? inter / uni : 0.0;
}

std::vector<int> detection_track_ids(const std::vector<Track>& tracks, int num_detections) {
  if (num_detections < 0) {
    throw std::invalid_argument("num_detections: expected >= 0, got " +
                                std::to_string(num_detections));
  }
  std::vector<int> ids(num_detections, -1);
  for (const Track& t : tracks) {
    if (t.detection_index < 0 || !t.confirmed) continue;
    if (t.detection_index >= num_detections) {
      throw std::invalid_argument("tracks: track " + std::to_string(t.track_id) +
                                  " has detection_index " + std::to_string(t.detection_index) +
                                  " >= num_detections = " + std::to_string(num_detections));
    }
    ids[t.detection_index] = t.track_id;
  }
  return ids;
}

SortTracker::SortTracker(const SortConfig& config, double high_score)
    : config_(config), high_score_(high_score) {
  config_.validate();
  if (!(high_score >= 0.0 && high_score <= 1.0)) {
    throw std::invalid_argument("high_score: expected a value in [0, 1], got " +
                                std::to_string(high_score));
  }
}

void SortTracker::reset() {
  entries_.clear();
  frame_count_ = 0;
  next_id_ = 1;
}

std::vector<Track> SortTracker::tracks() const {
  std::vector<Track> out;
  out.reserve(entries_.size());
  for (const Entry& e : entries_) out.push_back(e.track);
  return out;
}

std::vector<Track> SortTracker::update(const Boxes& boxes, const Eigen::VectorXd& scores,
                                       const Eigen::VectorXi& labels) {
  const int n = static_cast<int>(boxes.rows());
  if (scores.size() != n) {
    throw std::invalid_argument("scores: expected " + std::to_string(n) +
                                " entries (one per box), got " + std::to_string(scores.size()));
  }
  if (labels.size() != n) {
    throw std::invalid_argument("labels: expected " + std::to_string(n) +
                                " entries (one per box), got " + std::to_string(labels.size()));
  }
  for (int i = 0; i < n; ++i) {
    const auto b = boxes.row(i);
    if (!b.allFinite() || !(b(2) > b(0)) || !(b(3) > b(1))) {
      throw std::invalid_argument("boxes: row " + std::to_string(i) +
                                  " is not a finite box x1 y1 x2 y2 with x2 > x1 and y2 > y1");
    }
    if (!std::isfinite(scores(i))) {
      throw std::invalid_argument("scores: entry " + std::to_string(i) + " is not finite");
    }
  }

  ++frame_count_;
  // 1. Predict; a track whose prediction is not a box any more is dropped.
  for (Entry& e : entries_) {
    e.filter.predict();
    coast(e.track, e.filter.box());
  }
  entries_.erase(std::remove_if(entries_.begin(), entries_.end(),
                                [](const Entry& e) { return !e.track.box.allFinite(); }),
                 entries_.end());

  // 2. Assignment on 1 - IoU, then the IoU gate; 3b. the low-score stage.
  std::vector<char> det_matched(n, 0);
  std::vector<int> high, low;
  for (int d = 0; d < n; ++d) (scores(d) >= high_score_ ? high : low).push_back(d);
  associate(boxes, scores, labels, high, det_matched);
  if (!low.empty()) associate(boxes, scores, labels, low, det_matched);

  // 4. New tracks, in detection order.
  for (int d : high) {
    if (det_matched[d]) continue;
    const Eigen::Vector4d db = boxes.row(d).transpose();
    Entry e{Track{}, BoxKalmanFilter(db), false};
    e.track = born_track(next_id_, d, labels(d), scores(d), e.filter.box());
    entries_.push_back(std::move(e));
  }

  // 5. Confirmation; 6. erase the long unseen.
  confirm_and_erase(entries_, frame_count_, config_.min_hits, config_.max_age,
                    config_.persistent_confirmation);
  return tracks();
}

void SortTracker::associate(const Boxes& boxes, const Eigen::VectorXd& scores,
                            const Eigen::VectorXi& labels, const std::vector<int>& detections,
                            std::vector<char>& det_matched) {
  // The tracks no detection has taken in this frame yet (time_since_update 0 marks a match).
  std::vector<int> free_tracks;
  for (int k = 0; k < static_cast<int>(entries_.size()); ++k) {
    if (entries_[k].track.time_since_update > 0) free_tracks.push_back(k);
  }
  const int n = static_cast<int>(detections.size());
  const int m = static_cast<int>(free_tracks.size());
  if (n == 0 || m == 0) return;
  Eigen::MatrixXd iou(n, m);
  for (int i = 0; i < n; ++i) {
    const int d = detections[i];
    const Eigen::Vector4d db = boxes.row(d).transpose();
    for (int j = 0; j < m; ++j) {
      const Track& t = entries_[free_tracks[j]].track;
      iou(i, j) = (config_.class_aware && labels(d) != t.label) ? 0.0 : box_iou(db, t.box);
    }
  }
  const Eigen::MatrixXd cost = Eigen::MatrixXd::Ones(n, m) - iou;
  const Assignment a = linear_assignment(cost);
  for (int p = 0; p < a.size(); ++p) {
    const int i = a.rows[p], j = a.cols[p];
    if (iou(i, j) < config_.iou_threshold) continue;
    // 3. Update the matched track.
    const int d = detections[i];
    Entry& e = entries_[free_tracks[j]];
    e.filter.update(boxes.row(d).transpose());
    Track& t = e.track;
    t.hits += 1;
    t.hit_streak += 1;
    t.time_since_update = 0;
    t.score = scores(d);
    t.detection_index = d;
    t.box = e.filter.box();
    det_matched[d] = 1;
  }
}

}  // namespace motslam
