#include <utility>

#include "motslam/features/orb_matcher.h"
#include "motslam/io/archive.h"
#include "motslam/map/object_map.h"

namespace motslam {

namespace {

void save_poses(ArchiveWriter& w, const std::map<long, SE3>& poses) {
  w.size(poses.size());
  for (const auto& [id, T] : poses) {
    w.i64(id);
    w.se3(T);
  }
}

std::map<long, SE3> load_poses(ArchiveReader& r, const char* what) {
  std::map<long, SE3> poses;
  const std::size_t n = r.count(what, 8 + 56);
  for (std::size_t k = 0; k < n; ++k) {
    const long id = r.i64(what);
    poses[id] = r.se3(what);
  }
  if (poses.size() != n) r.fail(what, "repeated key");
  return poses;
}

}  // namespace

void ObjectPoint::save(ArchiveWriter& w) const {
  w.i64(id);
  w.i32(track_id);
  w.vector3(p_o);
  w.mat(descriptor);
  w.long_int_map(observations);
  w.i64(first_keyframe_id);
  w.i64(last_seen_frame);
  w.i32(visible);
  w.i32(found);
  w.boolean(bad);
}

ObjectPoint ObjectPoint::load(ArchiveReader& r) {
  ObjectPoint p;
  p.id = r.i64("object point");
  p.track_id = r.i32("object point");
  p.p_o = r.vector3("object point");
  p.descriptor = r.mat("object point descriptor");
  if (p.descriptor.rows != 1 || p.descriptor.cols != kOrbDescriptorBytes ||
      p.descriptor.type() != CV_8UC1) {
    r.fail("object point descriptor", "expected 1 x 32 uint8");
  }
  p.observations = r.long_int_map("object point observations");
  p.first_keyframe_id = r.i64("object point");
  p.last_seen_frame = r.i64("object point");
  p.visible = r.i32("object point");
  p.found = r.i32("object point");
  p.bad = r.boolean("object point");
  return p;
}

void ObjectState::save(ArchiveWriter& w) const {
  w.i32(track_id);
  w.i32(label);
  w.vector3(dims);
  w.size(measured_dims.size());
  for (const Eigen::Vector3d& d : measured_dims) w.vector3(d);
  w.se3(T_wo);
  w.boolean(has_pose);
  w.u8(static_cast<std::uint8_t>(source));
  w.i64(frame_id);
  w.f64(timestamp);
  for (int k = 0; k < 6; ++k) w.f64(velocity(k));
  save_poses(w, keyframe_poses);
  save_poses(w, keyframe_detections);
  w.size(points.size());
  for (const auto& [id, p] : points) {
    w.i64(id);
    p->save(w);
  }
  w.i32(num_tracked_points);
}

ObjectState ObjectState::load(ArchiveReader& r) {
  ObjectState o;
  o.track_id = r.i32("object");
  o.label = r.i32("object");
  o.dims = r.vector3("object size");
  const std::size_t nd = r.count("object sizes", 24);
  o.measured_dims.reserve(nd);
  for (std::size_t j = 0; j < nd; ++j) o.measured_dims.push_back(r.vector3("object sizes"));
  o.T_wo = r.se3("object pose");
  o.has_pose = r.boolean("object");
  const std::uint8_t source = r.u8("object pose source");
  if (source > static_cast<std::uint8_t>(ObjectPoseSource::kOptimized)) {
    r.fail("object pose source", "unknown value " + std::to_string(source));
  }
  o.source = static_cast<ObjectPoseSource>(source);
  o.frame_id = r.i64("object");
  o.timestamp = r.f64("object");
  for (int j = 0; j < 6; ++j) o.velocity(j) = r.f64("object velocity");
  o.keyframe_poses = load_poses(r, "object keyframe poses");
  o.keyframe_detections = load_poses(r, "object keyframe detections");
  const std::size_t np = r.count("object points", 16);
  for (std::size_t j = 0; j < np; ++j) {
    const long id = r.i64("object point");
    auto p = std::make_shared<ObjectPoint>(ObjectPoint::load(r));
    if (p->id != id) r.fail("object point", "id does not match its key");
    if (!o.points.emplace(id, std::move(p)).second) r.fail("object points", "repeated id");
  }
  o.num_tracked_points = r.i32("object");
  return o;
}

void ObjectMap::save(ArchiveWriter& w) const {
  w.size(objects_.size());
  for (const auto& [track_id, o] : objects_) {
    w.i32(track_id);
    o.save(w);
  }
  w.size(keyframe_objects_.size());
  for (const auto& [kf, ids] : keyframe_objects_) {
    w.i64(kf);
    w.int_set(ids);
  }
  w.i64(next_point_id_);
}

void ObjectMap::load(ArchiveReader& r) {
  objects_.clear();
  keyframe_objects_.clear();
  const std::size_t n = r.count("objects", 16);
  for (std::size_t k = 0; k < n; ++k) {
    const int key = r.i32("object");
    if (!objects_.emplace(key, ObjectState::load(r)).second) {
      r.fail("objects", "repeated track id");
    }
  }
  const std::size_t nk = r.count("keyframe objects", 16);
  for (std::size_t k = 0; k < nk; ++k) {
    const long kf = r.i64("keyframe objects");
    keyframe_objects_[kf] = r.int_set("keyframe objects");
  }
  if (keyframe_objects_.size() != nk) r.fail("keyframe objects", "repeated keyframe");
  next_point_id_ = r.i64("object map");
}

}  // namespace motslam
