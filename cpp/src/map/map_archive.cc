#include "motslam/io/archive.h"
#include "motslam/map/archive_refs.h"
#include "motslam/map/map.h"

namespace motslam {

void Map::save(ArchiveWriter& w, ArchiveSaveRefs& refs) const {
  w.i32(min_weight_);
  w.i64(next_keyframe_id_);
  w.i64(next_point_id_);
  w.size(keyframes_.size());
  for (const auto& [id, kf] : keyframes_) {
    w.i64(id);
    refs.write(w, kf);
  }
  w.size(points_.size());
  for (const auto& [id, mp] : points_) {
    w.i64(id);
    refs.write(w, mp);
  }
}

void Map::load(ArchiveReader& r, const ArchiveLoadRefs& refs) {
  min_weight_ = r.i32("map");
  next_keyframe_id_ = r.i64("map");
  next_point_id_ = r.i64("map");
  keyframes_.clear();
  keyframe_index_.clear();
  points_.clear();
  const std::size_t nk = r.count("map keyframes", 16);
  for (std::size_t k = 0; k < nk; ++k) {
    const long id = r.i64("map keyframes");
    auto kf = refs.keyframe(r, "map keyframes");
    if (!kf || kf->id() != id) r.fail("map keyframes", "id does not match its keyframe");
    keyframes_[id] = kf;
  }
  index_keyframes();
  const std::size_t np = r.count("map points", 16);
  for (std::size_t k = 0; k < np; ++k) {
    const long id = r.i64("map points");
    auto mp = refs.point(r, "map points");
    if (!mp || mp->id() != id) r.fail("map points", "id does not match its point");
    points_[id] = mp;
  }
  if (keyframes_.size() != nk || points_.size() != np) r.fail("map", "repeated id");
  for (const auto& mp : refs.all_points()) {
    check_observations(r, *this, mp->observations(), "map point observations");
  }
}

}  // namespace motslam
