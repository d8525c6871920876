#include "motslam/features/orb_matcher.h"
#include "motslam/io/archive.h"
#include "motslam/map/map_point.h"

namespace motslam {

void MapPoint::save(ArchiveWriter& w) const {
  w.i64(id_);
  w.vector3(p_w_);
  w.mat(descriptor_);
  w.long_int_map(observations_);
  w.vector3(normal_);
  w.f64(min_distance_);
  w.f64(max_distance_);
  w.i32(visible_);
  w.i32(found_);
  w.boolean(bad_);
  w.i64(first_keyframe_id_);
  w.i64(first_frame_id_);
  w.i64(reference_keyframe_id_);
  w.boolean(from_depth_);
  w.i64(last_local_map_frame);
  w.i64(last_seen_frame);
}

std::shared_ptr<MapPoint> MapPoint::load(ArchiveReader& r) {
  const long id = r.i64("map point");
  const Eigen::Vector3d p_w = r.vector3("map point");
  auto p = std::make_shared<MapPoint>(id, p_w, -1, -1);
  p->descriptor_ = r.mat("map point descriptor");
  if (p->descriptor_.rows != 1 || p->descriptor_.cols != kOrbDescriptorBytes ||
      p->descriptor_.type() != CV_8UC1) {
    r.fail("map point descriptor", "expected 1 x 32 uint8");
  }
  p->observations_ = r.long_int_map("map point observations");
  p->normal_ = r.vector3("map point");
  p->min_distance_ = r.f64("map point");
  p->max_distance_ = r.f64("map point");
  p->visible_ = r.i32("map point");
  p->found_ = r.i32("map point");
  p->bad_ = r.boolean("map point");
  p->first_keyframe_id_ = r.i64("map point");
  p->first_frame_id_ = r.i64("map point");
  p->reference_keyframe_id_ = r.i64("map point");
  p->from_depth_ = r.boolean("map point");
  p->last_local_map_frame = r.i64("map point");
  p->last_seen_frame = r.i64("map point");
  return p;
}

}  // namespace motslam
