#pragma once

// SORT multi-object tracking of 2D boxes (Bewley et al., ICIP 2016; MOTSLAM section III-B):
// one BoxKalmanFilter per track, predicted boxes assigned to the frame's detections by the
// Hungarian algorithm on 1 - IoU, matches below an IoU gate rejected, unmatched detections
// start tracks, tracks unseen for more than max_age frames erased.
//
// One update(), as abewley/sort's Sort.update (sort.py), step by step:
//   1. frame_count += 1. Every track predicts (BoxKalmanFilter::predict); age += 1; a track
//      that was not matched in the previous frame (time_since_update > 0) has its hit_streak
//      reset to 0; time_since_update += 1. Tracks whose predicted box is not finite are erased.
//   2. IoU of every (detection, track) pair; with class_aware, pairs whose labels differ get
//      IoU 0. linear_assignment on 1 - IoU (every pair allowed, min(N, T) pairs), then pairs
//      with IoU < iou_threshold are rejected (IoU == iou_threshold is kept, as in sort.py).
//   3. A matched track fuses its detection: hits += 1, hit_streak += 1, time_since_update = 0,
//      score = the detection's score.
//   3b. With a high_score > 0 (the constructor's), steps 2 and 3 see the detections scoring at least
//      high_score only; then the same assignment and gate pair the other detections with
//      the tracks left unmatched, and those matched are updated as in step 3.
//   4. Each unmatched detection (of the first stage), in increasing detection index, starts a
//      track with the next
//      id (1, 2, 3, ... in birth order, never reused until reset()): hits = hit_streak = age =
//      time_since_update = 0 (the creating detection is not counted as a hit, as in sort.py).
//   5. Confirmation: a track is confirmed in this frame when
//          hit_streak >= min_hits  or  frame_count <= min_hits,
//      which is sort.py's reporting rule without its "time_since_update < 1" part: sort.py
//      returns exactly the tracks with confirmed && time_since_update == 0 (confirmed &&
//      detection_index >= 0). A track born at frame f > min_hits with a detection in every
//      frame is thus confirmed from frame f + min_hits on, i.e. at its (min_hits + 1)-th
//      detection. With persistent_confirmation, a track once confirmed stays confirmed for
//      the rest of its life (through misses and a reset hit_streak), which sort.py does not do.
//   6. Tracks with time_since_update > max_age are erased (so a track survives max_age
//      frames without a detection and is gone after max_age + 1: the paper's delta).
//
// Differences from sort.py (both on purpose, both mirrored by the reference SORT in
// tests/python/test_mot_sort.py): its one-to-one shortcut (skip the assignment when every row and
// column has at most one IoU > threshold) is not taken, the assignment always runs; new tracks are
// made in increasing detection index (sort.py appends gate-rejected detections after the never-
// assigned ones). On the real RRC boxes either changes almost nothing (docs/experiments.md, SORT
// settings on the real RRC detections). Labels: a track keeps the label of the detection that
// created it; with class_aware (default) a detection can only match a track of its own label.
//
// Defaults: iou_threshold 0.3 (sort.py); max_age = 8, min_hits = 1, persistent confirmation, chosen
// by 2D CLEAR MOT on the real RRC car detections of KITTI tracking. MOTA is flat beyond max_age 8;
// min_hits 1 gives up a little MOTA against 0 but halves the ID switches and false positives,
// keeping single-frame false positives from becoming map objects (docs/experiments.md, SORT
// settings on the real RRC detections).

#include <vector>

#include <Eigen/Core>

#include "motslam/objects/box_kalman_filter.h"

namespace motslam {

struct SortConfig {
  /// A predicted box and a detection with IoU below this are not matched.
  double iou_threshold = 0.3;
  /// The paper's delta: a track unseen for more than this many frames is erased (>= 0).
  int max_age = 8;
  /// Consecutive matched frames (after the creating one) before a track is confirmed (>= 0).
  int min_hits = 1;
  /// A detection matches only tracks created with its label.
  bool class_aware = true;
  /// A confirmed track stays confirmed until it is erased.
  bool persistent_confirmation = true;

  /// Throws std::invalid_argument naming the field unless 0 <= iou_threshold <= 1,
  /// max_age >= 0 and min_hits >= 0.
  void validate() const;
};

/// One live track after an update.
struct Track {
  int track_id = 0;       ///< >= 1, stable for the track's life
  int label = 0;          ///< class id of the detection that created it
  double score = 0.0;     ///< score of its last matched (or creating) detection
  /// x1 y1 x2 y2 (px): the filter's box, i.e. the fused box when matched in this frame, the
  /// detection itself when created in this frame, the prediction otherwise.
  Eigen::Vector4d box = Eigen::Vector4d::Zero();
  bool confirmed = false;
  /// Index of this frame's detection that it was matched to or created from; -1 when none.
  int detection_index = -1;
  int hits = 0;               ///< matched detections, the creating one not counted
  int hit_streak = 0;         ///< matched detections in a row up to the last frame
  int age = 0;                ///< frames since creation
  int time_since_update = 0;  ///< frames since its last detection (0 = this frame)

  /// Archive (io/system_archive.h).
  void save(ArchiveWriter& w) const;
  static Track load(ArchiveReader& r);
};

class SortTracker {
 public:
  using Boxes = Eigen::Matrix<double, Eigen::Dynamic, 4, Eigen::RowMajor>;

  /// Detections scoring under `high_score` never start a track: they are matched in a second
  /// stage, to the tracks the first stage left unmatched (ByteTrack's low-score association),
  /// with the same IoU gate; 0: every detection is of the first stage (sort.py). Throws
  /// std::invalid_argument (SortConfig::validate, or high_score outside [0, 1]).
  explicit SortTracker(const SortConfig& config = SortConfig(), double high_score = 0.0);

  /// Tracks one frame of detections: boxes (N, 4) x1 y1 x2 y2 with x2 > x1 and y2 > y1, all
  /// finite; scores (N,), finite; labels (N,) class ids. Returns all live tracks in increasing
  /// track id. Throws std::invalid_argument naming the argument (and the row) for bad input;
  /// the tracker is then unchanged.
  std::vector<Track> update(const Boxes& boxes, const Eigen::VectorXd& scores,
                            const Eigen::VectorXi& labels);

  /// The live tracks after the last update (increasing track id).
  std::vector<Track> tracks() const;
  /// Back to the state after construction: no tracks, frame_count 0, ids restart at 1.
  void reset();

  const SortConfig& config() const { return config_; }
  double high_score() const { return high_score_; }
  /// Updates since construction or reset().
  long frame_count() const { return frame_count_; }

  /// Archive (io/system_archive.h): the tracks and counters, not the settings.
  void save(ArchiveWriter& w) const;
  void load(ArchiveReader& r);

 private:
  struct Entry {
    Track track;
    BoxKalmanFilter filter;
    bool was_confirmed;

    void save(ArchiveWriter& w) const;
    static Entry load(ArchiveReader& r);
  };

  // Steps 2 and 3 for `detections` (indices into boxes) and the tracks still unmatched.
  void associate(const Boxes& boxes, const Eigen::VectorXd& scores, const Eigen::VectorXi& labels,
                 const std::vector<int>& detections, std::vector<char>& det_matched);

  SortConfig config_;
  double high_score_ = 0.0;
  std::vector<Entry> entries_;  // increasing track id
  long frame_count_ = 0;
  int next_id_ = 1;
};

/// IoU of two boxes x1 y1 x2 y2 (sort.py's formula: intersection / (area_a + area_b -
/// intersection), with the intersection's width and height clamped at 0); 0 when the union is
/// not positive.
double box_iou(const Eigen::Vector4d& a, const Eigen::Vector4d& b);

/// Per detection of the frame (0 .. num_detections - 1): the id of the confirmed track matched
/// to or created from it, or -1 when it has none (no track or an unconfirmed one). The input
/// of label_keypoints.
std::vector<int> detection_track_ids(const std::vector<Track>& tracks, int num_detections);

}  // namespace motslam
