#include "motslam/map/map.h"

#include <algorithm>
#include <cmath>

#include "motslam/features/orb_matcher.h"

namespace motslam {

std::shared_ptr<KeyFrame> Map::add_keyframe(const Frame& frame) {
  auto kf = std::make_shared<KeyFrame>(next_keyframe_id_++, frame);
  keyframes_[kf->id()] = kf;
  if (keyframe_index_.empty() || keyframe_index_.back().first < kf->id()) {
    keyframe_index_.emplace_back(kf->id(), kf.get());
  } else {
    index_keyframes();  // a loaded map whose id counter lags its keyframes
  }
  return kf;
}

std::shared_ptr<MapPoint> Map::add_point(const Eigen::Vector3d& p_w, KeyFrame& kf, int index) {
  auto mp = std::make_shared<MapPoint>(next_point_id_++, p_w, kf.id(), kf.frame_id());
  points_[mp->id()] = mp;
  add_observation(mp, kf, index);
  update_point(*mp);
  return mp;
}

void Map::add_observation(const std::shared_ptr<MapPoint>& mp, KeyFrame& kf, int index) {
  mp->add_observation(kf.id(), index);
  kf.frame().set_map_point(index, mp);
}

void Map::erase_observation(const std::shared_ptr<MapPoint>& mp, long kf_id) {
  const auto it = mp->observations().find(kf_id);
  if (it == mp->observations().end()) return;
  if (auto kf = keyframe(kf_id)) kf->frame().clear_map_point(it->second);
  mp->erase_observation(kf_id);
  const int needed = mp->from_depth() ? 1 : 2;
  if (mp->num_observations() < needed) {
    erase_point(mp);
  } else {
    if (mp->reference_keyframe_id() == kf_id) {
      mp->set_reference_keyframe_id(mp->observations().begin()->first);
    }
    update_point(*mp);
  }
}

void Map::erase_point(const std::shared_ptr<MapPoint>& mp) {
  if (mp->bad()) return;
  mp->set_bad();
  for (const auto& [kf_id, index] : mp->observations()) {
    if (auto kf = keyframe(kf_id)) {
      if (kf->frame().map_point(index) == mp) kf->frame().clear_map_point(index);
    }
  }
  points_.erase(mp->id());
}

void Map::erase_keyframe(const std::shared_ptr<KeyFrame>& kf) {
  if (kf->bad()) return;
  kf->set_bad();
  for (long other : kf->best_covisibles()) {
    if (auto o = keyframe(other)) o->erase_covisibility(kf->id());
  }
  kf->clear_covisibility();
  keyframes_.erase(kf->id());
  const auto entry = index_entry(kf->id());
  if (entry != keyframe_index_.end() && entry->first == kf->id()) keyframe_index_.erase(entry);
  // Observations go after the keyframe left the map, so erase_observation does not touch its
  // associations; then its features go (only its pose is read again, by the trajectory), and
  // with them its references to the points, so that points it alone observed are freed.
  for (int i = 0; i < kf->frame().size(); ++i) {
    const auto mp = kf->frame().map_point(i);
    if (usable(mp)) erase_observation(mp, kf->id());
  }
  kf->release_features();
}

void Map::reset() {
  for (const auto& [id, mp] : points_) mp->set_bad();
  points_.clear();
  for (const auto& [id, kf] : keyframes_) kf->release_features();
  keyframes_.clear();
  keyframe_index_.clear();
}

void Map::index_keyframes() {
  keyframe_index_.clear();
  keyframe_index_.reserve(keyframes_.size());
  for (const auto& [id, kf] : keyframes_) keyframe_index_.emplace_back(id, kf.get());
}

std::vector<std::pair<long, const KeyFrame*>>::const_iterator Map::index_entry(long id) const {
  return std::lower_bound(keyframe_index_.begin(), keyframe_index_.end(), id,
                          [](const auto& entry, long key) { return entry.first < key; });
}

const KeyFrame* Map::find_keyframe(long id) const {
  const auto it = index_entry(id);
  return it != keyframe_index_.end() && it->first == id ? it->second : nullptr;
}

void Map::update_point(MapPoint& mp) const {
  if (mp.bad() || mp.observations().empty()) return;
  std::vector<cv::Mat> rows;
  for (const auto& [kf_id, index] : mp.observations()) {
    if (const auto kf = keyframe(kf_id)) rows.push_back(kf->frame().descriptor(index));
  }
  if (rows.empty()) return;
  cv::Mat all;
  cv::vconcat(rows, all);
  mp.set_descriptor(all.row(most_distinctive_descriptor(all)));
  update_view(mp);
}

void Map::update_view(MapPoint& mp) const {
  if (mp.bad() || mp.observations().empty()) return;
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();
  bool any = false;
  for (const auto& [kf_id, index] : mp.observations()) {
    const KeyFrame* kf = find_keyframe(kf_id);
    if (!kf) continue;
    normal += (mp.p_w() - kf->frame().centre()).normalized();
    any = true;
  }
  if (!any) return;
  const KeyFrame* ref = find_keyframe(mp.reference_keyframe_id());
  if (!ref || !mp.observed_by(ref->id())) {
    ref = find_keyframe(mp.observations().begin()->first);
    if (!ref) return;
    mp.set_reference_keyframe_id(ref->id());
  }
  const Frame& f = ref->frame();
  const int level = f.octave(mp.observations().at(ref->id()));
  const double dist = (mp.p_w() - f.centre()).norm();
  const double max_d = dist * f.scale_factor(level);
  const double min_d = max_d / f.scale_factor(f.orb().n_levels - 1);
  mp.set_view(normal.normalized(), min_d, max_d);
}

void Map::update_covisibility(KeyFrame& kf) {
  std::map<long, int> counts;
  for (int i = 0; i < kf.frame().size(); ++i) {
    const auto& mp = kf.frame().map_point(i);
    if (!usable(mp)) continue;
    for (const auto& [other, index] : mp->observations()) {
      if (other != kf.id()) ++counts[other];
    }
  }
  // Old edges may have weakened: drop them on both sides, then write the new ones.
  for (long other : kf.best_covisibles()) {
    if (auto o = keyframe(other)) o->erase_covisibility(kf.id());
  }
  kf.clear_covisibility();
  long best_id = -1;
  int best_w = 0;
  bool any = false;
  for (const auto& [other, w] : counts) {
    if (!keyframe(other)) continue;
    if (w > best_w) {
      best_w = w;
      best_id = other;
    }
    if (w >= min_weight_) {
      kf.set_covisibility(other, w);
      keyframe(other)->set_covisibility(kf.id(), w);
      any = true;
    }
  }
  if (!any && best_id >= 0) {
    kf.set_covisibility(best_id, best_w);
    keyframe(best_id)->set_covisibility(kf.id(), best_w);
  }
}

std::shared_ptr<KeyFrame> Map::keyframe(long id) const {
  const auto it = keyframes_.find(id);
  return it == keyframes_.end() ? nullptr : it->second;
}

std::shared_ptr<MapPoint> Map::point(long id) const {
  const auto it = points_.find(id);
  return it == points_.end() ? nullptr : it->second;
}

}  // namespace motslam
