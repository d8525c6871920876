#pragma once

// SORT's track bookkeeping, shared by SortTracker and World3dTracker so that both modes birth,
// coast, confirm and erase tracks by the same rules; only their association differs.

#include <algorithm>
#include <vector>

#include <Eigen/Core>

#include "motslam/objects/sort_tracker.h"

namespace motslam {

/// A frame passes without a match so far: age, streak and time since update; the box is the
/// filter's prediction.
inline void coast(Track& t, const Eigen::Vector4d& predicted_box) {
  t.age += 1;
  if (t.time_since_update > 0) t.hit_streak = 0;
  t.time_since_update += 1;
  t.detection_index = -1;
  t.box = predicted_box;
}

/// A new track for detection `index`, with the next id.
inline Track born_track(int& next_id, int index, int label, double score,
                        const Eigen::Vector4d& box) {
  Track t;
  t.track_id = next_id++;
  t.label = label;
  t.score = score;
  t.detection_index = index;
  t.box = box;
  return t;
}

/// Confirmation (min_hits in a row, every track in the first min_hits frames, or once and for
/// all with persistent confirmation), then erasure of the tracks unseen for over max_age.
/// Entry has members `track` (Track) and `was_confirmed` (bool).
template <class Entry>
void confirm_and_erase(std::vector<Entry>& entries, long frame_count, int min_hits,
                       int max_age, bool persistent_confirmation) {
  for (Entry& e : entries) {
    Track& t = e.track;
    t.confirmed = t.hit_streak >= min_hits || frame_count <= min_hits ||
                  (persistent_confirmation && e.was_confirmed);
    e.was_confirmed = t.confirmed;
  }
  entries.erase(std::remove_if(entries.begin(), entries.end(),
                               [&](const Entry& e) {
                                 return e.track.time_since_update > max_age;
                               }),
                entries.end());
}

}  // namespace motslam
