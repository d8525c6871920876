#include "motslam/map/object_map.h"

#include <stdexcept>
#include <string>

namespace motslam {

Eigen::Vector3d ObjectState::linear_velocity_w() const {
  return T_wo.rotation() * velocity.head<3>();
}

ObjectState* ObjectMap::find(int track_id) {
  auto it = objects_.find(track_id);
  return it == objects_.end() ? nullptr : &it->second;
}

const ObjectState* ObjectMap::find(int track_id) const {
  auto it = objects_.find(track_id);
  return it == objects_.end() ? nullptr : &it->second;
}

ObjectState& ObjectMap::add_object(int track_id, int label) {
  if (objects_.count(track_id) != 0) {
    throw std::invalid_argument("ObjectMap::add_object: track " + std::to_string(track_id) +
                                " already has an object");
  }
  ObjectState& o = objects_[track_id];
  o.track_id = track_id;
  o.label = label;
  return o;
}

void ObjectMap::erase_object(int track_id) {
  auto it = objects_.find(track_id);
  if (it == objects_.end()) return;
  for (auto& [id, p] : it->second.points) p->bad = true;
  objects_.erase(it);
  for (auto& [kf, ids] : keyframe_objects_) ids.erase(track_id);
}

std::shared_ptr<ObjectPoint> ObjectMap::add_point(ObjectState& object, const Eigen::Vector3d& p_o,
                                                  const cv::Mat& descriptor, long keyframe_id,
                                                  int index) {
  auto p = std::make_shared<ObjectPoint>();
  p->id = next_point_id_++;
  p->track_id = object.track_id;
  p->p_o = p_o;
  p->descriptor = descriptor.clone();
  p->observations[keyframe_id] = index;
  p->first_keyframe_id = keyframe_id;
  object.points[p->id] = p;
  return p;
}

void ObjectMap::erase_point(const std::shared_ptr<ObjectPoint>& point) {
  if (!point) return;
  point->bad = true;
  if (ObjectState* o = find(point->track_id)) o->points.erase(point->id);
}

void ObjectMap::set_keyframe_objects(long keyframe_id, const std::set<int>& track_ids) {
  keyframe_objects_[keyframe_id] = track_ids;
}

const std::set<int>& ObjectMap::objects_of(long keyframe_id) const {
  static const std::set<int> kEmpty;
  auto it = keyframe_objects_.find(keyframe_id);
  return it == keyframe_objects_.end() ? kEmpty : it->second;
}

std::vector<long> ObjectMap::object_covisibles(long keyframe_id) const {
  std::vector<long> out;
  const std::set<int>& mine = objects_of(keyframe_id);
  if (mine.empty()) return out;
  for (const auto& [kf, ids] : keyframe_objects_) {
    if (kf == keyframe_id) continue;
    for (int id : ids) {
      if (mine.count(id) != 0) {
        out.push_back(kf);
        break;
      }
    }
  }
  return out;
}

void ObjectMap::erase_keyframe(long keyframe_id) {
  keyframe_objects_.erase(keyframe_id);
  for (auto& [track_id, o] : objects_) {
    o.keyframe_poses.erase(keyframe_id);
    o.keyframe_detections.erase(keyframe_id);
    for (auto it = o.points.begin(); it != o.points.end();) {
      ObjectPoint& p = *it->second;
      if (p.observations.erase(keyframe_id) != 0 && p.observations.empty()) {
        p.bad = true;
        it = o.points.erase(it);
      } else {
        ++it;
      }
    }
  }
}

void ObjectMap::reset() {
  for (auto& [track_id, o] : objects_) {
    for (auto& [id, p] : o.points) p->bad = true;
  }
  objects_.clear();
  keyframe_objects_.clear();
}

int ObjectMap::num_points() const {
  int n = 0;
  for (const auto& [track_id, o] : objects_) n += static_cast<int>(o.points.size());
  return n;
}

}  // namespace motslam
