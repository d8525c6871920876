#include "motslam/objects/static_objects.h"

#include <algorithm>
#include <iterator>

#include "motslam/geometry/least_squares_slope.h"

namespace motslam {

void StaticObjectClassifier::add(int track_id, double t, const Eigen::Vector3d& centre_w,
                                 const Eigen::Vector3d& camera_w) {
  std::deque<Sample>& h = history_[track_id];
  if (!h.empty() && t <= h.back().t) return;
  h.push_back({t, centre_w, camera_w});
  while (!h.empty() && h.front().t < t - options_.window_seconds) h.pop_front();
}

void StaticObjectClassifier::retain(const std::set<int>& live) {
  for (auto it = history_.begin(); it != history_.end();) {
    it = live.count(it->first) ? std::next(it) : history_.erase(it);
  }
}

bool StaticObjectClassifier::speeds(int track_id, double* object_speed,
                                    double* camera_speed) const {
  const auto it = history_.find(track_id);
  if (it == history_.end()) return false;
  const std::deque<Sample>& h = it->second;
  if (static_cast<int>(h.size()) < std::max(2, options_.min_samples)) return false;
  if (h.back().t - h.front().t < 0.5 * options_.window_seconds) return false;
  const auto time = [](const Sample& s) { return s.t; };
  const auto v_object = least_squares_slope(h, time, [](const Sample& s) { return s.object; });
  const auto v_camera = least_squares_slope(h, time, [](const Sample& s) { return s.camera; });
  if (!v_object || !v_camera) return false;
  *object_speed = v_object->norm();
  *camera_speed = v_camera->norm();
  return true;
}

bool StaticObjectClassifier::is_static(int track_id) const {
  double v_object = 0.0, v_camera = 0.0;
  if (!speeds(track_id, &v_object, &v_camera)) return false;
  return v_object < std::max(options_.max_speed, options_.max_speed_ratio * v_camera);
}

}  // namespace motslam
