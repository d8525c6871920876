#include "motslam/map/keyframe.h"

#include <algorithm>
#include <stdexcept>
#include <string>
#include <utility>

#include "motslam/map/map_point.h"

namespace motslam {

int KeyFrame::weight(long other) const {
  const auto it = covisibility_.find(other);
  return it == covisibility_.end() ? 0 : it->second;
}

std::vector<long> KeyFrame::best_covisibles(int n) const {
  std::vector<std::pair<int, long>> order;
  order.reserve(covisibility_.size());
  for (const auto& [id, w] : covisibility_) order.emplace_back(-w, id);
  std::sort(order.begin(), order.end());
  std::vector<long> out;
  for (const auto& [w, id] : order) {
    if (n >= 0 && static_cast<int>(out.size()) >= n) break;
    out.push_back(id);
  }
  return out;
}

void KeyFrame::release_features() {
  if (!frame_) return;
  T_cw_ = frame_->T_cw();
  frame_.reset();
}

void KeyFrame::throw_released() const {
  throw std::logic_error("keyframe " + std::to_string(id_) +
                         ": its features were released (the keyframe left the map)");
}

int KeyFrame::num_tracked_points(int min_observations) const {
  if (!frame_) return 0;
  int n = 0;
  for (int i = 0; i < frame_->size(); ++i) {
    const auto& mp = frame_->map_point(i);
    if (usable(mp) && mp->num_observations() >= min_observations) ++n;
  }
  return n;
}

double KeyFrame::median_depth() const {
  std::vector<double> z;
  const Frame& f = frame();
  for (int i = 0; i < f.size(); ++i) {
    const auto& mp = f.map_point(i);
    if (usable(mp)) z.push_back((T_cw() * mp->p_w()).z());
  }
  if (z.empty()) return -1.0;
  std::nth_element(z.begin(), z.begin() + z.size() / 2, z.end());
  return z[z.size() / 2];
}

}  // namespace motslam
