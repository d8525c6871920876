#include "motslam/map/archive_refs.h"

#include <stdexcept>
#include <string>

#include "motslam/io/archive.h"
#include "motslam/map/map.h"

namespace motslam {

namespace {

// The index of `key`; at its first sight `entry` is appended to the table, unless it is
// closed.
template <typename K, typename T>
std::size_t index_of(const K* key, const T* entry, std::unordered_map<const K*, std::size_t>& index,
                     std::vector<const T*>& table, bool closed, const char* name) {
  const auto [it, added] = index.emplace(key, table.size());
  if (added) {
    if (closed) {
      index.erase(it);
      throw std::logic_error(std::string("ArchiveSaveRefs: a new reference into the ") + name +
                             " table after it was written");
    }
    table.push_back(entry);
  }
  return it->second;
}

template <typename T>
std::shared_ptr<T> at(const std::vector<std::shared_ptr<T>>& table, std::int64_t k,
                      ArchiveReader& r, const char* kind, const char* what) {
  if (k == -1) return nullptr;
  if (k < 0 || static_cast<std::uint64_t>(k) >= table.size()) {
    r.fail(what, std::string(kind) + " index " + std::to_string(k) + " out of range");
  }
  return table[static_cast<std::size_t>(k)];
}

}  // namespace

// --- saving ---

std::int64_t ArchiveSaveRefs::index(const std::shared_ptr<KeyFrame>& kf) {
  if (!kf) return -1;
  return static_cast<std::int64_t>(
      index_of(kf.get(), kf.get(), keyframe_index_, keyframes_, keyframes_closed_, "keyframe"));
}

std::int64_t ArchiveSaveRefs::index(const std::shared_ptr<MapPoint>& mp) {
  if (!mp) return -1;
  return static_cast<std::int64_t>(
      index_of(mp.get(), mp.get(), point_index_, points_, points_closed_, "map point"));
}

std::size_t ArchiveSaveRefs::features_index(const Frame& frame) {
  // Copies of a frame share its grid, so the grid names the features.
  return index_of(&frame.grid(), &frame, features_index_, features_, features_closed_,
                  "frame features");
}

void ArchiveSaveRefs::write(ArchiveWriter& w, const std::shared_ptr<KeyFrame>& kf) {
  w.i64(index(kf));
}

void ArchiveSaveRefs::write(ArchiveWriter& w, const std::shared_ptr<MapPoint>& mp) {
  w.i64(index(mp));
}

void ArchiveSaveRefs::write(ArchiveWriter& w, const std::vector<std::shared_ptr<KeyFrame>>& kfs) {
  w.size(kfs.size());
  for (const auto& kf : kfs) write(w, kf);
}

void ArchiveSaveRefs::write(ArchiveWriter& w, const std::vector<std::shared_ptr<MapPoint>>& mps) {
  w.size(mps.size());
  for (const auto& mp : mps) write(w, mp);
}

void ArchiveSaveRefs::save_keyframes(ArchiveWriter& w) {
  keyframes_closed_ = true;
  w.size(keyframes_.size());
  for (const KeyFrame* kf : keyframes_) kf->save(w, *this);
}

void ArchiveSaveRefs::save_points(ArchiveWriter& w) {
  points_closed_ = true;
  w.size(points_.size());
  for (const MapPoint* mp : points_) mp->save(w);
}

void ArchiveSaveRefs::save_features(ArchiveWriter& w) {
  features_closed_ = true;
  w.size(features_.size());
  for (const Frame* f : features_) f->save_features(w);
}

// --- loading ---

void ArchiveLoadRefs::load_features(ArchiveReader& r) {
  const std::size_t n = r.count("frame features", 8);
  features_.reserve(n);
  for (std::size_t k = 0; k < n; ++k) features_.push_back(Frame::load_features(r, camera_, orb_));
}

void ArchiveLoadRefs::load_points(ArchiveReader& r) {
  const std::size_t n = r.count("map points", 8);
  points_.reserve(n);
  for (std::size_t k = 0; k < n; ++k) points_.push_back(MapPoint::load(r));
}

void ArchiveLoadRefs::load_keyframes(ArchiveReader& r) {
  const std::size_t n = r.count("keyframes", 8);
  keyframes_.reserve(n);
  for (std::size_t k = 0; k < n; ++k) keyframes_.push_back(KeyFrame::load(r, *this));
}

std::shared_ptr<KeyFrame> ArchiveLoadRefs::keyframe(ArchiveReader& r, const char* what) const {
  return at(keyframes_, r.i64(what), r, "keyframe", what);
}

std::shared_ptr<MapPoint> ArchiveLoadRefs::point(ArchiveReader& r, const char* what) const {
  return point(r.i64(what), r, what);
}

std::shared_ptr<MapPoint> ArchiveLoadRefs::point(std::int64_t index, ArchiveReader& r,
                                                 const char* what) const {
  return at(points_, index, r, "map point", what);
}

std::vector<std::shared_ptr<KeyFrame>> ArchiveLoadRefs::keyframes(ArchiveReader& r,
                                                                  const char* what) const {
  const std::size_t n = r.count(what, 8);
  std::vector<std::shared_ptr<KeyFrame>> v;
  v.reserve(n);
  for (std::size_t k = 0; k < n; ++k) v.push_back(keyframe(r, what));
  return v;
}

std::vector<std::shared_ptr<MapPoint>> ArchiveLoadRefs::points(ArchiveReader& r,
                                                               const char* what) const {
  const std::size_t n = r.count(what, 8);
  std::vector<std::shared_ptr<MapPoint>> v;
  v.reserve(n);
  for (std::size_t k = 0; k < n; ++k) v.push_back(point(r, what));
  return v;
}

const Frame& ArchiveLoadRefs::features(std::uint64_t index, ArchiveReader& r,
                                       const char* what) const {
  if (index >= features_.size()) r.fail(what, "index out of range");
  return features_[static_cast<std::size_t>(index)];
}

void check_observations(ArchiveReader& r, const Map& map,
                        const std::map<long, int>& observations, const char* what) {
  for (const auto& [kf_id, index] : observations) {
    const auto it = map.keyframes().find(kf_id);
    if (it == map.keyframes().end() || it->second->released()) continue;
    const std::size_t n = it->second->frame().keypoints().size();
    if (index < 0 || static_cast<std::size_t>(index) >= n) {
      r.fail(what, "keypoint index " + std::to_string(index) + " of keyframe " +
                       std::to_string(kf_id) + " out of range");
    }
  }
}

}  // namespace motslam
