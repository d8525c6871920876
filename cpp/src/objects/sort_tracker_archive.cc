#include "motslam/io/archive.h"
#include "motslam/objects/sort_tracker.h"

namespace motslam {

void Track::save(ArchiveWriter& w) const {
  w.i32(track_id);
  w.i32(label);
  w.f64(score);
  for (int k = 0; k < 4; ++k) w.f64(box(k));
  w.boolean(confirmed);
  w.i32(detection_index);
  w.i32(hits);
  w.i32(hit_streak);
  w.i32(age);
  w.i32(time_since_update);
}

Track Track::load(ArchiveReader& r) {
  Track t;
  t.track_id = r.i32("track");
  t.label = r.i32("track");
  t.score = r.f64("track");
  for (int k = 0; k < 4; ++k) t.box(k) = r.f64("track box");
  t.confirmed = r.boolean("track");
  t.detection_index = r.i32("track");
  t.hits = r.i32("track");
  t.hit_streak = r.i32("track");
  t.age = r.i32("track");
  t.time_since_update = r.i32("track");
  return t;
}

void SortTracker::Entry::save(ArchiveWriter& w) const {
  track.save(w);
  filter.save(w);
  w.boolean(was_confirmed);
}

SortTracker::Entry SortTracker::Entry::load(ArchiveReader& r) {
  const Track track = Track::load(r);
  const BoxKalmanFilter filter = BoxKalmanFilter::load(r);
  const bool was_confirmed = r.boolean("track");
  return Entry{track, filter, was_confirmed};
}

void SortTracker::save(ArchiveWriter& w) const {
  w.size(entries_.size());
  for (const Entry& e : entries_) e.save(w);
  w.i64(frame_count_);
  w.i32(next_id_);
}

void SortTracker::load(ArchiveReader& r) {
  const std::size_t n = r.count("tracks", 64);
  entries_.clear();
  for (std::size_t k = 0; k < n; ++k) entries_.push_back(Entry::load(r));
  frame_count_ = r.i64("sort");
  next_id_ = r.i32("sort");
}

}  // namespace motslam
