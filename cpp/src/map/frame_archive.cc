#include <cmath>
#include <stdexcept>
#include <string>
#include <utility>

#include "motslam/io/archive.h"
#include "motslam/map/archive_refs.h"
#include "motslam/map/frame.h"

namespace motslam {

namespace {

constexpr std::size_t kKeypointBytes = 7 * 4;

void save_keypoint(ArchiveWriter& w, const cv::KeyPoint& k) {
  w.f32(k.pt.x);
  w.f32(k.pt.y);
  w.f32(k.size);
  w.f32(k.angle);
  w.f32(k.response);
  w.i32(k.octave);
  w.i32(k.class_id);
}

cv::KeyPoint load_keypoint(ArchiveReader& r) {
  cv::KeyPoint k;
  k.pt.x = r.f32("keypoint");
  k.pt.y = r.f32("keypoint");
  k.size = r.f32("keypoint");
  k.angle = r.f32("keypoint");
  k.response = r.f32("keypoint");
  k.octave = r.i32("keypoint");
  k.class_id = r.i32("keypoint");
  return k;
}

// PinholeCamera and OrbConfig live below the archive (geometry/, features/): the frame, their
// one holder in a file besides the Config, encodes them through their public faces.
void save_camera(ArchiveWriter& w, const PinholeCamera& c) {
  w.f64(c.fx());
  w.f64(c.fy());
  w.f64(c.cx());
  w.f64(c.cy());
  w.i32(c.width());
  w.i32(c.height());
}

PinholeCamera load_camera(ArchiveReader& r) {
  const double fx = r.f64("camera"), fy = r.f64("camera"), cx = r.f64("camera"),
               cy = r.f64("camera");
  const int width = r.i32("camera"), height = r.i32("camera");
  try {
    return PinholeCamera(fx, fy, cx, cy, width, height);
  } catch (const std::invalid_argument& e) {
    r.fail("camera", e.what());
  }
}

void save_orb(ArchiveWriter& w, const OrbConfig& o) {
  w.i32(o.n_features);
  w.f64(o.scale_factor);
  w.i32(o.n_levels);
  w.i32(o.ini_fast);
  w.i32(o.min_fast);
}

OrbConfig load_orb(ArchiveReader& r) {
  OrbConfig o;
  o.n_features = r.i32("orb config");
  o.scale_factor = r.f64("orb config");
  o.n_levels = r.i32("orb config");
  o.ini_fast = r.i32("orb config");
  o.min_fast = r.i32("orb config");
  return o;
}

}  // namespace

void Frame::save_features(ArchiveWriter& w) const {
  w.i64(id_);
  w.f64(timestamp_);
  save_camera(w, camera_);
  save_orb(w, orb_);
  w.size(keypoints_.size());
  for (const cv::KeyPoint& k : keypoints_) save_keypoint(w, k);
  w.mat(descriptors_);
  w.size(depth_.size());
  for (const float d : depth_) w.f32(d);
}

Frame Frame::load_features(ArchiveReader& r, const PinholeCamera& config_camera,
                           const OrbConfig& config_orb) {
  const long id = r.i64("frame id");
  const double timestamp = r.f64("frame timestamp");
  const PinholeCamera camera = load_camera(r);
  const OrbConfig orb = load_orb(r);
  const PinholeCamera& expected = config_camera;
  if (camera.width() != expected.width() || camera.height() != expected.height() ||
      camera.fx() != expected.fx() || camera.fy() != expected.fy() ||
      camera.cx() != expected.cx() || camera.cy() != expected.cy()) {
    r.fail("frame camera", "differs from the config's camera");
  }
  if (orb.n_levels != config_orb.n_levels || orb.scale_factor != config_orb.scale_factor) {
    r.fail("frame ORB settings", "differ from the config's");
  }
  Frame f(id, timestamp, camera, orb);
  const std::size_t n = r.count("keypoints", kKeypointBytes);
  f.keypoints_.reserve(n);
  for (std::size_t k = 0; k < n; ++k) {
    const cv::KeyPoint kp = load_keypoint(r);
    const bool inside = kp.pt.x >= 0.0f && kp.pt.x < static_cast<float>(camera.width()) &&
                        kp.pt.y >= 0.0f && kp.pt.y < static_cast<float>(camera.height());
    if (!inside || !(kp.size > 0.0f) || !std::isfinite(kp.size) || !std::isfinite(kp.angle) ||
        kp.octave < 0 || kp.octave >= orb.n_levels) {
      r.fail("keypoints", "a keypoint outside the image or with an invalid size, angle or "
                          "octave");
    }
    f.keypoints_.push_back(kp);
  }
  f.descriptors_ = r.mat("descriptors");
  if (static_cast<std::size_t>(f.descriptors_.rows) != n ||
      (n > 0 &&
       (f.descriptors_.cols != kOrbDescriptorBytes || f.descriptors_.type() != CV_8UC1))) {
    r.fail("descriptors", "expected " + std::to_string(n) + " x 32 uint8");
  }
  if (r.count("keypoint depths", 4) != n) r.fail("keypoint depths", "expected one per keypoint");
  f.depth_.resize(n);
  for (std::size_t k = 0; k < n; ++k) f.depth_[k] = r.f32("keypoint depths");
  try {
    f.grid_ = std::make_shared<const KeypointGrid>(f.keypoints_, camera.width(), camera.height());
  } catch (const std::invalid_argument& e) {
    r.fail("keypoints", e.what());
  }
  return f;
}

void Frame::save(ArchiveWriter& w, ArchiveSaveRefs& refs) const {
  w.size(refs.features_index(*this));
  w.size(labels_.size());
  for (const int l : labels_) w.i32(l);
  w.bools(static_object_);
  w.size(map_points_.size());
  for (const auto& mp : map_points_) w.i32(static_cast<std::int32_t>(refs.index(mp)));
  w.bools(outlier_);
  w.se3(T_cw_);
}

Frame Frame::load(ArchiveReader& r, const ArchiveLoadRefs& refs) {
  Frame f = refs.features(r.u64("frame features"), r, "frame features");
  const std::size_t n = f.keypoints_.size();
  if (r.count("labels", 4) != n) r.fail("labels", "expected one per keypoint");
  f.labels_.resize(n);
  for (std::size_t k = 0; k < n; ++k) f.labels_[k] = r.i32("labels");
  f.static_object_ = r.bools("static-object flags");
  if (f.static_object_.size() != n) r.fail("static-object flags", "expected one per keypoint");
  if (r.count("map points", 4) != n) r.fail("map points", "expected one per keypoint");
  f.map_points_.resize(n);
  for (std::size_t k = 0; k < n; ++k) {
    f.map_points_[k] = refs.point(r.i32("map points"), r, "map points");
  }
  f.outlier_ = r.bools("outlier flags");
  if (f.outlier_.size() != n) r.fail("outlier flags", "expected one per keypoint");
  f.T_cw_ = r.se3("frame pose");
  return f;
}

void Frame::save_optional(ArchiveWriter& w, ArchiveSaveRefs& refs,
                          const std::optional<Frame>& frame) {
  w.boolean(frame.has_value());
  if (frame) frame->save(w, refs);
}

std::optional<Frame> Frame::load_optional(ArchiveReader& r, const ArchiveLoadRefs& refs,
                                          const char* what) {
  if (!r.boolean(what)) return std::nullopt;
  return load(r, refs);
}

}  // namespace motslam
