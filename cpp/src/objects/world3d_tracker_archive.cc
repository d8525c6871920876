#include "motslam/io/archive.h"
#include "motslam/objects/world3d_tracker.h"

namespace motslam {

void World3dTracker::Entry::save(ArchiveWriter& w) const {
  track.save(w);
  filter.save(w);
  w.boolean(filter3d.has_value());
  if (filter3d) filter3d->save(w);
  w.boolean(was_confirmed);
  w.boolean(pending.has_value());
  if (pending) w.matrix(*pending);
}

World3dTracker::Entry World3dTracker::Entry::load(ArchiveReader& r) {
  const Track track = Track::load(r);
  const BoxKalmanFilter filter = BoxKalmanFilter::load(r);
  std::optional<Box3dKalmanFilter> filter3d;
  if (r.boolean("3D track")) filter3d = Box3dKalmanFilter::load(r);
  const bool was_confirmed = r.boolean("3D track");
  std::optional<Eigen::Matrix<double, 7, 1>> pending;
  if (r.boolean("3D track")) pending = r.matrix<Eigen::Matrix<double, 7, 1>>("3D track box");
  return Entry{track, filter, filter3d, was_confirmed, pending};
}

void World3dTracker::save(ArchiveWriter& w) const {
  w.size(entries_.size());
  for (const Entry& e : entries_) e.save(w);
  w.i64(frame_count_);
  w.i32(next_id_);
}

void World3dTracker::load(ArchiveReader& r) {
  const std::size_t n = r.count("3D tracks", 64);
  entries_.clear();
  for (std::size_t k = 0; k < n; ++k) entries_.push_back(Entry::load(r));
  frame_count_ = r.i64("world3d");
  next_id_ = r.i32("world3d");
}

}  // namespace motslam
