#include "motslam/static_objects.h"

#include <algorithm>
#include <iterator>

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
  double t_mean = 0.0;
  Eigen::Vector3d o_mean = Eigen::Vector3d::Zero(), c_mean = Eigen::Vector3d::Zero();
  for (const Sample& s : h) {
    t_mean += s.t;
    o_mean += s.object;
    c_mean += s.camera;
  }
  const double n = static_cast<double>(h.size());
  t_mean /= n;
  o_mean /= n;
  c_mean /= n;
  double stt = 0.0;
  Eigen::Vector3d sto = Eigen::Vector3d::Zero(), stc = Eigen::Vector3d::Zero();
  for (const Sample& s : h) {
    const double dt = s.t - t_mean;
    stt += dt * dt;
    sto += dt * (s.object - o_mean);
    stc += dt * (s.camera - c_mean);
  }
  if (!(stt > 0.0)) return false;
  *object_speed = (sto / stt).norm();
  *camera_speed = (stc / stt).norm();
  return true;
}

bool StaticObjectClassifier::is_static(int track_id) const {
  double v_object = 0.0, v_camera = 0.0;
  if (!speeds(track_id, &v_object, &v_camera)) return false;
  return v_object < std::max(options_.max_speed, options_.max_speed_ratio * v_camera);
}

}  // namespace motslam
