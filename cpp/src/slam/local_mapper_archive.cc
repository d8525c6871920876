#include "motslam/io/archive.h"
#include "motslam/map/archive_refs.h"
#include "motslam/slam/local_mapper.h"

namespace motslam {

void LocalMappingStats::save(ArchiveWriter& w) const {
  for (const int v : {local_keyframes, fixed_keyframes, dropped_fixed_keyframes, local_points,
                      ba_outliers, culled_points, culled_keyframes, bounded_keyframes,
                      triangulated_points, fused_points, object_ba_objects,
                      object_ba_object_poses, object_ba_points, object_ba_observations,
                      object_ba_outliers}) {
    w.i32(v);
  }
  w.f64(ba_seconds);
}

LocalMappingStats LocalMappingStats::load(ArchiveReader& r) {
  LocalMappingStats s;
  for (int* v : {&s.local_keyframes, &s.fixed_keyframes, &s.dropped_fixed_keyframes,
                 &s.local_points, &s.ba_outliers, &s.culled_points, &s.culled_keyframes,
                 &s.bounded_keyframes, &s.triangulated_points, &s.fused_points,
                 &s.object_ba_objects, &s.object_ba_object_poses, &s.object_ba_points,
                 &s.object_ba_observations, &s.object_ba_outliers}) {
    *v = r.i32("local mapping stats");
  }
  s.ba_seconds = r.f64("local mapping stats");
  return s;
}

void LocalMapper::save(ArchiveWriter& w, ArchiveSaveRefs& refs) const {
  refs.write(w, recent_points_);
  stats_.save(w);
}

void LocalMapper::load(ArchiveReader& r, const ArchiveLoadRefs& refs) {
  recent_points_ = refs.points(r, "local mapper recent points");
  stats_ = LocalMappingStats::load(r);
}

}  // namespace motslam
