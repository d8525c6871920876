#include "motslam/io/system_archive.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cmath>
#include <cstring>
#include <limits>
#include <deque>
#include <map>
#include <mutex>
#include <set>
#include <type_traits>
#include <unordered_map>
#include <utility>

#include "motslam/version.h"

namespace motslam {

namespace {

constexpr std::size_t kMagicSize = 8;
// magic, format version, file size
constexpr std::size_t kFixedHeader = kMagicSize + 4 + 8;
constexpr std::size_t kChecksumSize = 4;

// --- frames' features ---

void write_keypoint(ArchiveWriter& w, const cv::KeyPoint& k) {
  w.f32(k.pt.x);
  w.f32(k.pt.y);
  w.f32(k.size);
  w.f32(k.angle);
  w.f32(k.response);
  w.i32(k.octave);
  w.i32(k.class_id);
}
constexpr std::size_t kKeypointBytes = 7 * 4;

cv::KeyPoint read_keypoint(ArchiveReader& r) {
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

void write_camera(ArchiveWriter& w, const PinholeCamera& c) {
  w.f64(c.fx());
  w.f64(c.fy());
  w.f64(c.cx());
  w.f64(c.cy());
  w.i32(c.width());
  w.i32(c.height());
}

PinholeCamera read_camera(ArchiveReader& r) {
  const double fx = r.f64("camera"), fy = r.f64("camera"), cx = r.f64("camera"),
               cy = r.f64("camera");
  const int width = r.i32("camera"), height = r.i32("camera");
  try {
    return PinholeCamera(fx, fy, cx, cy, width, height);
  } catch (const std::invalid_argument& e) {
    r.fail("camera", e.what());
  }
}

void write_orb(ArchiveWriter& w, const OrbConfig& o) {
  w.i32(o.n_features);
  w.f64(o.scale_factor);
  w.i32(o.n_levels);
  w.i32(o.ini_fast);
  w.i32(o.min_fast);
}

OrbConfig read_orb(ArchiveReader& r) {
  OrbConfig o;
  o.n_features = r.i32("orb config");
  o.scale_factor = r.f64("orb config");
  o.n_levels = r.i32("orb config");
  o.ini_fast = r.i32("orb config");
  o.min_fast = r.i32("orb config");
  return o;
}

template <typename K, typename V, typename WK, typename WV>
void write_map(ArchiveWriter& w, const std::map<K, V>& m, WK&& wk, WV&& wv) {
  w.size(m.size());
  for (const auto& [k, v] : m) {
    wk(k);
    wv(v);
  }
}

void write_long_int_map(ArchiveWriter& w, const std::map<long, int>& m) {
  write_map(w, m, [&](long k) { w.i64(k); }, [&](int v) { w.i32(v); });
}

std::map<long, int> read_long_int_map(ArchiveReader& r, const char* what) {
  std::map<long, int> m;
  const std::size_t n = r.count(what, 12);
  for (std::size_t k = 0; k < n; ++k) {
    const long key = r.i64(what);
    m[key] = r.i32(what);
  }
  if (m.size() != n) r.fail(what, "repeated key");
  return m;
}

void write_bools(ArchiveWriter& w, const std::vector<bool>& v) {
  w.size(v.size());
  for (bool b : v) w.boolean(b);
}

std::vector<bool> read_bools(ArchiveReader& r, const char* what) {
  const std::size_t n = r.count(what, 1);
  std::vector<bool> v(n);
  for (std::size_t k = 0; k < n; ++k) v[k] = r.boolean(what);
  return v;
}

void write_int_set(ArchiveWriter& w, const std::set<int>& s) {
  w.size(s.size());
  for (int v : s) w.i32(v);
}

std::set<int> read_int_set(ArchiveReader& r, const char* what) {
  const std::size_t n = r.count(what, 4);
  std::set<int> s;
  for (std::size_t k = 0; k < n; ++k) s.insert(r.i32(what));
  if (s.size() != n) r.fail(what, "repeated entry");
  return s;
}

void write_vector3(ArchiveWriter& w, const Eigen::Vector3d& v) {
  w.f64(v.x());
  w.f64(v.y());
  w.f64(v.z());
}

Eigen::Vector3d read_vector3(ArchiveReader& r, const char* what) {
  Eigen::Vector3d v;
  v.x() = r.f64(what);
  v.y() = r.f64(what);
  v.z() = r.f64(what);
  return v;
}

// Per-track histories of timed samples that carry two 3D vectors (the static-object
// classifier's and the standing-object fusion's): their count, then per track its id, its
// sample count and the samples (t, *a, *b).
template <class Sample>
void write_timed_histories(ArchiveWriter& w, const std::map<int, std::deque<Sample>>& histories,
                           Eigen::Vector3d Sample::*a, Eigen::Vector3d Sample::*b) {
  w.size(histories.size());
  for (const auto& [id, h] : histories) {
    w.i32(id);
    w.size(h.size());
    for (const Sample& s : h) {
      w.f64(s.t);
      write_vector3(w, s.*a);
      write_vector3(w, s.*b);
    }
  }
}

/// write_timed_histories' inverse; errors name `history`, `samples` (a track's count) and
/// `sample`.
template <class Sample>
std::map<int, std::deque<Sample>> read_timed_histories(ArchiveReader& r, const char* history,
                                                       const char* samples, const char* sample,
                                                       Eigen::Vector3d Sample::*a,
                                                       Eigen::Vector3d Sample::*b) {
  std::map<int, std::deque<Sample>> out;
  const std::size_t n = r.count(history, 12);
  for (std::size_t k = 0; k < n; ++k) {
    const int id = r.i32(history);
    const std::size_t ns = r.count(samples, 56);
    std::deque<Sample>& h = out[id];
    for (std::size_t j = 0; j < ns; ++j) {
      Sample s;
      s.t = r.f64(sample);
      s.*a = read_vector3(r, sample);
      s.*b = read_vector3(r, sample);
      h.push_back(s);
    }
  }
  if (out.size() != n) r.fail(history, "repeated id");
  return out;
}

// Messages quote bytes of the file (a setting's name): a corrupt one must not make the message
// invalid UTF-8, which Python would turn into a UnicodeDecodeError instead of the ValueError.
std::string printable(const std::string& message) {
  std::string out;
  out.reserve(message.size());
  for (const char c : message) {
    const auto b = static_cast<unsigned char>(c);
    if (b >= 0x20 && b < 0x7f) {
      out += c;
    } else {
      static const char* const kHex = "0123456789abcdef";
      out += "\\x";
      out += kHex[b >> 4];
      out += kHex[b & 0xf];
    }
  }
  return out;
}

[[noreturn]] void fail_named(const std::string& name, const std::string& message) {
  throw ArchiveError(name + ": " + printable(message));
}

}  // namespace

// --- saving ---

struct SystemArchive::Saver {
  const System& sys;
  ArchiveWriter& w;
  // Tables: shared objects by address, in the order first met.
  std::unordered_map<const KeypointGrid*, std::size_t> block_index;
  std::vector<const Frame*> blocks;
  std::unordered_map<const MapPoint*, std::size_t> point_index;
  std::vector<const MapPoint*> points;
  std::unordered_map<const KeyFrame*, std::size_t> keyframe_index;
  std::vector<const KeyFrame*> keyframes;

  void add(const std::shared_ptr<KeyFrame>& kf) {
    if (kf && keyframe_index.emplace(kf.get(), keyframes.size()).second) {
      keyframes.push_back(kf.get());
    }
  }
  void add(const std::shared_ptr<MapPoint>& mp) {
    if (mp && point_index.emplace(mp.get(), points.size()).second) points.push_back(mp.get());
  }
  void add(const Frame& f) {
    if (block_index.emplace(f.grid_.get(), blocks.size()).second) blocks.push_back(&f);
    for (const auto& mp : f.map_points_) add(mp);
  }

  void collect() {
    const Tracker& t = *sys.tracker_;
    for (const auto& [id, kf] : sys.map_->keyframes_) add(kf);
    for (const auto& rec : sys.records_) add(rec.reference);
    add(t.reference_kf_);
    for (const auto& kf : t.local_keyframes_) add(kf);
    for (const auto& [id, mp] : sys.map_->points_) add(mp);
    for (std::size_t k = 0; k < keyframes.size(); ++k) {
      if (keyframes[k]->frame_) add(*keyframes[k]->frame_);
    }
    if (t.last_frame_) add(*t.last_frame_);
    if (t.init_reference_) add(*t.init_reference_);
    for (const auto& mp : t.local_points_) add(mp);
    for (const auto& mp : t.visible_points_) add(mp);
    for (const auto& mp : sys.mapper_->recent_points_) add(mp);
  }

  void ref(const std::shared_ptr<KeyFrame>& kf) {
    w.i64(kf ? static_cast<std::int64_t>(keyframe_index.at(kf.get())) : -1);
  }
  void ref(const std::shared_ptr<MapPoint>& mp) {
    w.i64(mp ? static_cast<std::int64_t>(point_index.at(mp.get())) : -1);
  }
  template <typename P>
  void refs(const std::vector<std::shared_ptr<P>>& v) {
    w.size(v.size());
    for (const auto& p : v) ref(p);
  }

  void block(const Frame& f) {
    w.i64(f.id_);
    w.f64(f.timestamp_);
    write_camera(w, f.camera_);
    write_orb(w, f.orb_);
    w.size(f.keypoints_.size());
    for (const auto& k : f.keypoints_) write_keypoint(w, k);
    w.mat(f.descriptors_);
    w.size(f.depth_.size());
    for (float d : f.depth_) w.f32(d);
  }

  void frame(const Frame& f) {
    w.size(block_index.at(f.grid_.get()));
    w.size(f.labels_.size());
    for (int l : f.labels_) w.i32(l);
    write_bools(w, f.static_object_);
    w.size(f.map_points_.size());
    for (const auto& mp : f.map_points_) {
      w.i32(mp ? static_cast<std::int32_t>(point_index.at(mp.get())) : -1);
    }
    write_bools(w, f.outlier_);
    w.se3(f.T_cw_);
  }

  void optional_frame(const std::optional<Frame>& f) {
    w.boolean(f.has_value());
    if (f) frame(*f);
  }

  void point(const MapPoint& p) {
    w.i64(p.id_);
    write_vector3(w, p.p_w_);
    w.mat(p.descriptor_);
    write_long_int_map(w, p.observations_);
    write_vector3(w, p.normal_);
    w.f64(p.min_distance_);
    w.f64(p.max_distance_);
    w.i32(p.visible_);
    w.i32(p.found_);
    w.boolean(p.bad_);
    w.i64(p.first_keyframe_id_);
    w.i64(p.first_frame_id_);
    w.i64(p.reference_keyframe_id_);
    w.boolean(p.from_depth_);
    w.i64(p.last_local_map_frame);
    w.i64(p.last_seen_frame);
  }

  void keyframe(const KeyFrame& kf) {
    w.i64(kf.id_);
    w.i64(kf.frame_id_);
    w.se3(kf.T_cw_);
    optional_frame(kf.frame_);
    write_long_int_map(w, kf.covisibility_);
    w.boolean(kf.bad_);
  }

  void map() {
    const Map& m = *sys.map_;
    w.i32(m.min_weight_);
    w.i64(m.next_keyframe_id_);
    w.i64(m.next_point_id_);
    w.size(m.keyframes_.size());
    for (const auto& [id, kf] : m.keyframes_) {
      w.i64(id);
      ref(kf);
    }
    w.size(m.points_.size());
    for (const auto& [id, mp] : m.points_) {
      w.i64(id);
      ref(mp);
    }
  }

  void tracker() {
    const Tracker& t = *sys.tracker_;
    w.u8(static_cast<std::uint8_t>(t.state_));
    optional_frame(t.last_frame_);
    optional_frame(t.init_reference_);
    w.se3(t.init_reference_T_cw_);
    w.boolean(t.reinitializing_);
    w.se3(t.velocity_);
    w.boolean(t.has_velocity_);
    ref(t.reference_kf_);
    refs(t.local_keyframes_);
    refs(t.local_points_);
    refs(t.visible_points_);
    w.i64(t.search_stamp_);
    w.i64(t.last_keyframe_frame_id_);
    w.i64(t.last_relocalization_frame_id_);
    w.i32(t.lost_frames_);
    w.i32(t.inliers_);
    w.i32(t.last_inliers_);
  }

  void mapper() {
    const LocalMapper& m = *sys.mapper_;
    refs(m.recent_points_);
    const LocalMappingStats& s = m.stats_;
    for (int v : {s.local_keyframes, s.fixed_keyframes, s.dropped_fixed_keyframes,
                  s.local_points, s.ba_outliers, s.culled_points, s.culled_keyframes,
                  s.bounded_keyframes, s.triangulated_points, s.fused_points,
                  s.object_ba_objects, s.object_ba_object_poses, s.object_ba_points,
                  s.object_ba_observations, s.object_ba_outliers}) {
      w.i32(v);
    }
    w.f64(s.ba_seconds);
  }

  void object_point(const ObjectPoint& p) {
    w.i64(p.id);
    w.i32(p.track_id);
    write_vector3(w, p.p_o);
    w.mat(p.descriptor);
    write_long_int_map(w, p.observations);
    w.i64(p.first_keyframe_id);
    w.i64(p.last_seen_frame);
    w.i32(p.visible);
    w.i32(p.found);
    w.boolean(p.bad);
  }

  void se3_map(const std::map<long, SE3>& m) {
    w.size(m.size());
    for (const auto& [id, T] : m) {
      w.i64(id);
      w.se3(T);
    }
  }

  void object_map() {
    const ObjectMap& m = *sys.object_map_;
    w.size(m.objects_.size());
    for (const auto& [track_id, o] : m.objects_) {
      w.i32(track_id);
      w.i32(o.track_id);
      w.i32(o.label);
      write_vector3(w, o.dims);
      w.size(o.measured_dims.size());
      for (const auto& d : o.measured_dims) write_vector3(w, d);
      w.se3(o.T_wo);
      w.boolean(o.has_pose);
      w.u8(static_cast<std::uint8_t>(o.source));
      w.i64(o.frame_id);
      w.f64(o.timestamp);
      for (int k = 0; k < 6; ++k) w.f64(o.velocity(k));
      se3_map(o.keyframe_poses);
      se3_map(o.keyframe_detections);
      w.size(o.points.size());
      for (const auto& [id, p] : o.points) {
        w.i64(id);
        object_point(*p);
      }
      w.i32(o.num_tracked_points);
    }
    w.size(m.keyframe_objects_.size());
    for (const auto& [kf, ids] : m.keyframe_objects_) {
      w.i64(kf);
      write_int_set(w, ids);
    }
    w.i64(m.next_point_id_);
  }

  void object_tracker() {
    const ObjectTracker& t = *sys.object_tracker_;
    w.size(t.results_.size());
    for (const auto& [id, res] : t.results_) {
      w.i32(id);
      w.boolean(res.detected);
      for (const std::optional<SE3>* T :
           {&res.T_wo_detection, &res.T_co_detection, &res.T_wo_output}) {
        w.boolean(T->has_value());
        if (*T) w.se3(**T);
      }
      w.size(res.inliers.size());
      for (const auto& [point_id, kp] : res.inliers) {
        w.i64(point_id);
        w.i32(kp);
      }
      w.i32(res.num_matches);
    }
    write_bools(w, t.smooth_);
    write_int_set(w, t.velocity_known_);
    w.i64(t.frame_id_);
    w.i32(t.created_points_);
    write_timed_histories(w, t.standing_.history_, &StandingObjectFusion::Sample::centre,
                          &StandingObjectFusion::Sample::camera);
  }

  void sort() {
    const SortTracker& s = sys.sort_;
    w.size(s.entries_.size());
    for (const auto& e : s.entries_) {
      const Track& t = e.track;
      w.i32(t.track_id);
      w.i32(t.label);
      w.f64(t.score);
      for (int k = 0; k < 4; ++k) w.f64(t.box(k));
      w.boolean(t.confirmed);
      w.i32(t.detection_index);
      w.i32(t.hits);
      w.i32(t.hit_streak);
      w.i32(t.age);
      w.i32(t.time_since_update);
      w.matrix(e.filter.x_);
      w.matrix(e.filter.P_);
      w.boolean(e.was_confirmed);
    }
    w.i64(s.frame_count_);
    w.i32(s.next_id_);
  }

  void static_objects() {
    write_timed_histories(w, sys.static_objects_.history_,
                          &StaticObjectClassifier::Sample::object,
                          &StaticObjectClassifier::Sample::camera);
  }

  void system() {
    w.size(sys.records_.size());
    for (const auto& rec : sys.records_) {
      w.f64(rec.timestamp);
      w.se3(rec.T_wc);
      ref(rec.reference);
      w.se3(rec.T_cr);
    }
    w.size(sys.detections_.size());
    for (const Detections& d : sys.detections_) {
      w.matrix(d.boxes);
      w.matrix(d.scores);
      w.matrix(d.labels);
      w.mat(d.instance_map);
      w.matrix(d.boxes3d);
    }
    w.i64(sys.next_frame_id_);
  }

  void write_all() {
    collect();
    w.size(blocks.size());
    for (const Frame* f : blocks) block(*f);
    w.size(points.size());
    for (const MapPoint* p : points) point(*p);
    w.size(keyframes.size());
    for (const KeyFrame* kf : keyframes) keyframe(*kf);
    map();
    tracker();
    mapper();
    object_map();
    object_tracker();
    sort();
    static_objects();
    system();
  }
};

std::vector<std::uint8_t> SystemArchive::serialize(const System& system) {
  const std::lock_guard<std::mutex> lock(system.mutex_);
  ArchiveWriter w;
  w.bytes(kMagic, kMagicSize);
  w.u32(kFormatVersion);
  const std::size_t size_at = w.position();
  w.u64(0);  // the file size, patched below
  w.string(version());
  write_config(w, system.config_);
  Saver saver{system, w, {}, {}, {}, {}, {}, {}};
  saver.write_all();
  w.patch_u64(size_at, static_cast<std::uint64_t>(w.position() + kChecksumSize));
  w.u32(crc32(w.data().data(), w.data().size()));
  return std::move(w.data());
}

// --- loading ---

struct SystemArchive::Loader {
  ArchiveReader& r;
  System& sys;
  std::optional<Frame> prototype;
  std::vector<Frame> blocks;  // features of each block, the rest empty
  std::vector<std::shared_ptr<MapPoint>> points;
  std::vector<std::shared_ptr<KeyFrame>> keyframes;

  std::shared_ptr<KeyFrame> keyframe_ref(const char* what) {
    const std::int64_t k = r.i64(what);
    if (k == -1) return nullptr;
    if (k < 0 || static_cast<std::uint64_t>(k) >= keyframes.size()) {
      r.fail(what, "keyframe index " + std::to_string(k) + " out of range");
    }
    return keyframes[static_cast<std::size_t>(k)];
  }
  std::shared_ptr<MapPoint> point_ref(std::int64_t k, const char* what) {
    if (k == -1) return nullptr;
    if (k < 0 || static_cast<std::uint64_t>(k) >= points.size()) {
      r.fail(what, "map point index " + std::to_string(k) + " out of range");
    }
    return points[static_cast<std::size_t>(k)];
  }
  std::vector<std::shared_ptr<KeyFrame>> keyframe_refs(const char* what) {
    const std::size_t n = r.count(what, 8);
    std::vector<std::shared_ptr<KeyFrame>> v;
    v.reserve(n);
    for (std::size_t k = 0; k < n; ++k) v.push_back(keyframe_ref(what));
    return v;
  }
  std::vector<std::shared_ptr<MapPoint>> point_refs(const char* what) {
    const std::size_t n = r.count(what, 8);
    std::vector<std::shared_ptr<MapPoint>> v;
    v.reserve(n);
    for (std::size_t k = 0; k < n; ++k) v.push_back(point_ref(r.i64(what), what));
    return v;
  }

  void make_prototype() {
    const Config& c = sys.config_;
    const cv::Mat blank(c.camera.height(), c.camera.width(), CV_8UC1, cv::Scalar(0));
    prototype.emplace(0, 0.0, blank, cv::Mat(), sys.extractor_, c.camera, c.min_depth,
                      c.max_depth);
  }

  // The engine indexes images, grids and per-octave tables with these: a checksum-valid file
  // from a buggy writer must not reach them with values out of range.
  void check_features(const Frame& f) {
    const Config& c = sys.config_;
    const PinholeCamera& cam = f.camera_;
    if (cam.width() != c.camera.width() || cam.height() != c.camera.height() ||
        cam.fx() != c.camera.fx() || cam.fy() != c.camera.fy() || cam.cx() != c.camera.cx() ||
        cam.cy() != c.camera.cy()) {
      r.fail("frame camera", "differs from the config's camera");
    }
    if (f.orb_.n_levels != c.orb.n_levels || f.orb_.scale_factor != c.orb.scale_factor) {
      r.fail("frame ORB settings", "differ from the config's");
    }
    for (const cv::KeyPoint& k : f.keypoints_) {
      const bool inside = k.pt.x >= 0.0f && k.pt.x < static_cast<float>(cam.width()) &&
                          k.pt.y >= 0.0f && k.pt.y < static_cast<float>(cam.height());
      if (!inside || !(k.size > 0.0f) || !std::isfinite(k.size) || !std::isfinite(k.angle) ||
          k.octave < 0 || k.octave >= f.orb_.n_levels) {
        r.fail("keypoints", "a keypoint outside the image or with an invalid size, angle or "
                            "octave");
      }
    }
  }

  void check_descriptor(const cv::Mat& d, const char* what) {
    if (d.rows != 1 || d.cols != kOrbDescriptorBytes || d.type() != CV_8UC1) {
      r.fail(what, "expected 1 x 32 uint8");
    }
  }

  // Observations index their keyframe's keypoints.
  void check_observations(const std::map<long, int>& observations, const char* what) {
    for (const auto& [kf_id, index] : observations) {
      const auto it = sys.map_->keyframes_.find(kf_id);
      if (it == sys.map_->keyframes_.end() || it->second->released()) continue;
      const std::size_t n = it->second->frame().keypoints_.size();
      if (index < 0 || static_cast<std::size_t>(index) >= n) {
        r.fail(what, "keypoint index " + std::to_string(index) + " of keyframe " +
                         std::to_string(kf_id) + " out of range");
      }
    }
  }

  void check_references() {
    for (const auto& p : points) check_observations(p->observations_, "map point observations");
    for (const auto& [track_id, object] : sys.object_map_->objects_) {
      for (const auto& [id, p] : object.points) {
        check_observations(p->observations, "object point observations");
      }
    }
  }

  void block() {
    Frame f = *prototype;
    f.id_ = r.i64("frame id");
    f.timestamp_ = r.f64("frame timestamp");
    f.camera_ = read_camera(r);
    f.orb_ = read_orb(r);
    const std::size_t n = r.count("keypoints", kKeypointBytes);
    f.keypoints_.clear();
    f.keypoints_.reserve(n);
    for (std::size_t k = 0; k < n; ++k) f.keypoints_.push_back(read_keypoint(r));
    check_features(f);
    f.descriptors_ = r.mat("descriptors");
    if (static_cast<std::size_t>(f.descriptors_.rows) != n ||
        (n > 0 && (f.descriptors_.cols != kOrbDescriptorBytes ||
                   f.descriptors_.type() != CV_8UC1))) {
      r.fail("descriptors", "expected " + std::to_string(n) + " x 32 uint8");
    }
    const std::size_t nd = r.count("keypoint depths", 4);
    if (nd != n) r.fail("keypoint depths", "expected one per keypoint");
    f.depth_.resize(n);
    for (std::size_t k = 0; k < n; ++k) f.depth_[k] = r.f32("keypoint depths");
    try {
      f.grid_ = std::make_shared<const KeypointGrid>(f.keypoints_, f.camera_.width(),
                                                     f.camera_.height());
    } catch (const std::invalid_argument& e) {
      r.fail("keypoints", e.what());
    }
    f.labels_.clear();
    f.static_object_.clear();
    f.map_points_.clear();
    f.outlier_.clear();
    blocks.push_back(std::move(f));
  }

  Frame frame() {
    const std::size_t b = r.u64("frame features");
    if (b >= blocks.size()) r.fail("frame features", "index out of range");
    Frame f = blocks[b];
    const std::size_t n = f.keypoints_.size();
    if (r.count("labels", 4) != n) r.fail("labels", "expected one per keypoint");
    f.labels_.resize(n);
    for (std::size_t k = 0; k < n; ++k) f.labels_[k] = r.i32("labels");
    f.static_object_ = read_bools(r, "static-object flags");
    if (f.static_object_.size() != n) r.fail("static-object flags", "expected one per keypoint");
    if (r.count("map points", 4) != n) r.fail("map points", "expected one per keypoint");
    f.map_points_.resize(n);
    for (std::size_t k = 0; k < n; ++k) {
      f.map_points_[k] = point_ref(r.i32("map points"), "map points");
    }
    f.outlier_ = read_bools(r, "outlier flags");
    if (f.outlier_.size() != n) r.fail("outlier flags", "expected one per keypoint");
    f.T_cw_ = r.se3("frame pose");
    return f;
  }

  std::optional<Frame> optional_frame(const char* what) {
    if (!r.boolean(what)) return std::nullopt;
    return frame();
  }

  std::shared_ptr<MapPoint> point() {
    const long id = r.i64("map point");
    const Eigen::Vector3d p_w = read_vector3(r, "map point");
    auto p = std::make_shared<MapPoint>(id, p_w, -1, -1);
    p->descriptor_ = r.mat("map point descriptor");
    check_descriptor(p->descriptor_, "map point descriptor");
    p->observations_ = read_long_int_map(r, "map point observations");
    p->normal_ = read_vector3(r, "map point");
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

  std::shared_ptr<KeyFrame> keyframe() {
    const long id = r.i64("keyframe");
    const long frame_id = r.i64("keyframe");
    const SE3 T_cw = r.se3("keyframe pose");
    std::optional<Frame> f = optional_frame("keyframe frame");
    auto kf = std::make_shared<KeyFrame>(id, f ? *f : *prototype);
    kf->frame_id_ = frame_id;
    kf->T_cw_ = T_cw;
    kf->frame_ = std::move(f);
    kf->covisibility_ = read_long_int_map(r, "keyframe covisibility");
    kf->bad_ = r.boolean("keyframe");
    return kf;
  }

  void map() {
    Map& m = *sys.map_;
    m.min_weight_ = r.i32("map");
    m.next_keyframe_id_ = r.i64("map");
    m.next_point_id_ = r.i64("map");
    const std::size_t nk = r.count("map keyframes", 16);
    for (std::size_t k = 0; k < nk; ++k) {
      const long id = r.i64("map keyframes");
      auto kf = keyframe_ref("map keyframes");
      if (!kf || kf->id() != id) r.fail("map keyframes", "id does not match its keyframe");
      m.keyframes_[id] = kf;
    }
    const std::size_t np = r.count("map points", 16);
    for (std::size_t k = 0; k < np; ++k) {
      const long id = r.i64("map points");
      auto mp = point_ref(r.i64("map points"), "map points");
      if (!mp || mp->id() != id) r.fail("map points", "id does not match its point");
      m.points_[id] = mp;
    }
    if (m.keyframes_.size() != nk || m.points_.size() != np) r.fail("map", "repeated id");
  }

  void tracker() {
    Tracker& t = *sys.tracker_;
    const std::uint8_t state = r.u8("tracker state");
    if (state > static_cast<std::uint8_t>(TrackingState::kNewMap)) {
      r.fail("tracker state", "unknown value " + std::to_string(state));
    }
    t.state_ = static_cast<TrackingState>(state);
    t.last_frame_ = optional_frame("tracker last frame");
    t.init_reference_ = optional_frame("tracker init reference");
    t.init_reference_T_cw_ = r.se3("tracker");
    t.reinitializing_ = r.boolean("tracker");
    t.velocity_ = r.se3("tracker velocity");
    t.has_velocity_ = r.boolean("tracker");
    t.reference_kf_ = keyframe_ref("tracker reference keyframe");
    t.local_keyframes_ = keyframe_refs("tracker local keyframes");
    t.local_points_ = point_refs("tracker local points");
    t.visible_points_ = point_refs("tracker visible points");
    t.search_stamp_ = r.i64("tracker");
    t.last_keyframe_frame_id_ = r.i64("tracker");
    t.last_relocalization_frame_id_ = r.i64("tracker");
    t.lost_frames_ = r.i32("tracker");
    t.inliers_ = r.i32("tracker");
    t.last_inliers_ = r.i32("tracker");
    if (t.state_ != TrackingState::kInitializing && !t.last_frame_) {
      r.fail("tracker", "a tracking state without a last frame");
    }
  }

  void mapper() {
    LocalMapper& m = *sys.mapper_;
    m.recent_points_ = point_refs("local mapper recent points");
    LocalMappingStats& s = m.stats_;
    for (int* v : {&s.local_keyframes, &s.fixed_keyframes, &s.dropped_fixed_keyframes,
                   &s.local_points, &s.ba_outliers, &s.culled_points, &s.culled_keyframes,
                   &s.bounded_keyframes, &s.triangulated_points, &s.fused_points,
                   &s.object_ba_objects, &s.object_ba_object_poses, &s.object_ba_points,
                   &s.object_ba_observations, &s.object_ba_outliers}) {
      *v = r.i32("local mapping stats");
    }
    s.ba_seconds = r.f64("local mapping stats");
  }

  std::map<long, SE3> se3_map(const char* what) {
    std::map<long, SE3> m;
    const std::size_t n = r.count(what, 8 + 56);
    for (std::size_t k = 0; k < n; ++k) {
      const long id = r.i64(what);
      m[id] = r.se3(what);
    }
    if (m.size() != n) r.fail(what, "repeated key");
    return m;
  }

  void object_map() {
    ObjectMap& m = *sys.object_map_;
    const std::size_t n = r.count("objects", 16);
    for (std::size_t k = 0; k < n; ++k) {
      const int key = r.i32("object");
      ObjectState o;
      o.track_id = r.i32("object");
      o.label = r.i32("object");
      o.dims = read_vector3(r, "object size");
      const std::size_t nd = r.count("object sizes", 24);
      o.measured_dims.reserve(nd);
      for (std::size_t j = 0; j < nd; ++j) {
        o.measured_dims.push_back(read_vector3(r, "object sizes"));
      }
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
      o.keyframe_poses = se3_map("object keyframe poses");
      o.keyframe_detections = se3_map("object keyframe detections");
      const std::size_t np = r.count("object points", 16);
      for (std::size_t j = 0; j < np; ++j) {
        const long id = r.i64("object point");
        auto p = std::make_shared<ObjectPoint>();
        p->id = r.i64("object point");
        p->track_id = r.i32("object point");
        p->p_o = read_vector3(r, "object point");
        p->descriptor = r.mat("object point descriptor");
        check_descriptor(p->descriptor, "object point descriptor");
        p->observations = read_long_int_map(r, "object point observations");
        p->first_keyframe_id = r.i64("object point");
        p->last_seen_frame = r.i64("object point");
        p->visible = r.i32("object point");
        p->found = r.i32("object point");
        p->bad = r.boolean("object point");
        if (p->id != id) r.fail("object point", "id does not match its key");
        if (!o.points.emplace(id, std::move(p)).second) r.fail("object points", "repeated id");
      }
      o.num_tracked_points = r.i32("object");
      if (!m.objects_.emplace(key, std::move(o)).second) r.fail("objects", "repeated track id");
    }
    const std::size_t nk = r.count("keyframe objects", 16);
    for (std::size_t k = 0; k < nk; ++k) {
      const long kf = r.i64("keyframe objects");
      m.keyframe_objects_[kf] = read_int_set(r, "keyframe objects");
    }
    if (m.keyframe_objects_.size() != nk) r.fail("keyframe objects", "repeated keyframe");
    m.next_point_id_ = r.i64("object map");
  }

  void object_tracker() {
    ObjectTracker& t = *sys.object_tracker_;
    const std::size_t n = r.count("object results", 10);
    for (std::size_t k = 0; k < n; ++k) {
      const int id = r.i32("object result");
      ObjectFrameResult res;
      res.detected = r.boolean("object result");
      for (std::optional<SE3>* T : {&res.T_wo_detection, &res.T_co_detection, &res.T_wo_output}) {
        if (r.boolean("object result")) *T = r.se3("object result pose");
      }
      const std::size_t ni = r.count("object result inliers", 12);
      res.inliers.reserve(ni);
      for (std::size_t j = 0; j < ni; ++j) {
        const long point_id = r.i64("object result inliers");
        res.inliers.emplace_back(point_id, r.i32("object result inliers"));
      }
      res.num_matches = r.i32("object result");
      if (!t.results_.emplace(id, std::move(res)).second) r.fail("object results", "repeated id");
    }
    t.smooth_ = read_bools(r, "object tracker smooth flags");
    t.velocity_known_ = read_int_set(r, "object tracker velocities");
    t.frame_id_ = r.i64("object tracker");
    t.created_points_ = r.i32("object tracker");
    t.standing_.history_ = read_timed_histories(
        r, "standing-object history", "standing-object samples", "standing-object sample",
        &StandingObjectFusion::Sample::centre, &StandingObjectFusion::Sample::camera);
  }

  void sort() {
    SortTracker& s = sys.sort_;
    const std::size_t n = r.count("tracks", 64);
    s.entries_.clear();
    for (std::size_t k = 0; k < n; ++k) {
      Track t;
      t.track_id = r.i32("track");
      t.label = r.i32("track");
      t.score = r.f64("track");
      for (int j = 0; j < 4; ++j) t.box(j) = r.f64("track box");
      t.confirmed = r.boolean("track");
      t.detection_index = r.i32("track");
      t.hits = r.i32("track");
      t.hit_streak = r.i32("track");
      t.age = r.i32("track");
      t.time_since_update = r.i32("track");
      BoxKalmanFilter filter(Eigen::Vector4d(0.0, 0.0, 1.0, 1.0));
      filter.x_ = r.matrix<BoxKalmanFilter::State>("track filter state");
      filter.P_ = r.matrix<BoxKalmanFilter::Covariance>("track filter covariance");
      const bool was_confirmed = r.boolean("track");
      s.entries_.push_back(SortTracker::Entry{t, filter, was_confirmed});
    }
    s.frame_count_ = r.i64("sort");
    s.next_id_ = r.i32("sort");
  }

  void static_objects() {
    sys.static_objects_.history_ = read_timed_histories(
        r, "static-object history", "static-object samples", "static-object sample",
        &StaticObjectClassifier::Sample::object, &StaticObjectClassifier::Sample::camera);
  }

  void system() {
    const std::size_t n = r.count("trajectory records", 8 + 56 + 8 + 56);
    sys.records_.reserve(n);
    for (std::size_t k = 0; k < n; ++k) {
      System::FrameRecord rec{0.0, SE3(), nullptr, SE3()};
      rec.timestamp = r.f64("trajectory record");
      rec.T_wc = r.se3("trajectory record");
      rec.reference = keyframe_ref("trajectory record");
      rec.T_cr = r.se3("trajectory record");
      sys.records_.push_back(rec);
    }
    const std::size_t nd = r.count("detections", 16);
    for (std::size_t k = 0; k < nd; ++k) {
      Detections d;
      d.boxes = r.matrix<decltype(d.boxes)>("detection boxes");
      d.scores = r.matrix<Eigen::VectorXd>("detection scores");
      d.labels = r.matrix<Eigen::VectorXi>("detection labels");
      d.instance_map = r.mat("detection instance map");
      d.boxes3d = r.matrix<decltype(d.boxes3d)>("detection 3D boxes");
      sys.detections_.push_back(std::move(d));
    }
    sys.next_frame_id_ = r.i64("system");
  }

  void read_all() {
    make_prototype();
    const std::size_t nb = r.count("frame features", 8);
    blocks.reserve(nb);
    for (std::size_t k = 0; k < nb; ++k) block();
    const std::size_t np = r.count("map points", 8);
    points.reserve(np);
    for (std::size_t k = 0; k < np; ++k) points.push_back(point());
    const std::size_t nk = r.count("keyframes", 8);
    keyframes.reserve(nk);
    for (std::size_t k = 0; k < nk; ++k) keyframes.push_back(keyframe());
    map();
    tracker();
    mapper();
    object_map();
    object_tracker();
    sort();
    static_objects();
    system();
    check_references();
  }
};

std::unique_ptr<System> SystemArchive::deserialize(const std::uint8_t* data, std::size_t size,
                                                   const std::string& name) {
  const std::size_t head = std::min(size, kMagicSize);
  if (head == 0 || std::memcmp(data, kMagic, head) != 0) {
    fail_named(name, "not a motslam map file (its first bytes are not the magic \"MOTSLAM\")");
  }
  if (size < kFixedHeader) {
    fail_named(name, "truncated: " + std::to_string(size) + " bytes, shorter than the header");
  }
  ArchiveReader header(data, size);
  std::uint8_t magic[kMagicSize];
  header.bytes(magic, kMagicSize, "magic");
  const std::uint32_t format = header.u32("format version");
  if (format != kFormatVersion) {
    fail_named(name, "format version " + std::to_string(format) + ", this build reads " +
                         std::to_string(kFormatVersion));
  }
  const std::uint64_t declared = header.u64("file size");
  if (size < declared) {
    fail_named(name, "truncated: " + std::to_string(size) + " of " + std::to_string(declared) +
                         " bytes");
  }
  if (size > declared) {
    fail_named(name, "corrupt: " + std::to_string(size) + " bytes, the header says " +
                         std::to_string(declared));
  }
  if (size < kFixedHeader + kChecksumSize) fail_named(name, "corrupt: no room for the checksum");
  const std::size_t body = size - kChecksumSize;
  ArchiveReader tail(data + body, kChecksumSize);
  const std::uint32_t stored = tail.u32("checksum");
  const std::uint32_t actual = crc32(data, body);
  if (stored != actual) {
    fail_named(name, "corrupt: checksum mismatch (CRC-32 of the content " +
                         std::to_string(actual) + ", stored " + std::to_string(stored) + ")");
  }
  try {
    ArchiveReader r(data, body);
    r.bytes(magic, kMagicSize, "magic");
    r.u32("format version");
    r.u64("file size");
    r.string("library version");
    const Config config = read_config(r);
    std::unique_ptr<System> sys;
    try {
      sys = std::make_unique<System>(config);
    } catch (const std::invalid_argument& e) {
      r.fail("config", e.what());
    }
    Loader loader{r, *sys, std::nullopt, {}, {}, {}};
    loader.read_all();
    if (r.remaining() != 0) {
      r.fail("end of state", std::to_string(r.remaining()) + " unread bytes");
    }
    return sys;
  } catch (const ArchiveError& e) {
    fail_named(name, e.what());
  }
}

// --- files ---

namespace {

// Makes a rename into the directory of `path` durable. Best effort: some file systems refuse
// fsync on a directory, and the file itself is already on disk.
void sync_directory_of(const std::string& path) {
  const std::size_t slash = path.find_last_of('/');
  // "name" lies in ".", "/name" in "/".
  const std::string dir = slash == std::string::npos
                              ? std::string(".")
                              : path.substr(0, std::max<std::size_t>(slash, 1));
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY);
  if (fd < 0) return;
  (void)::fsync(fd);
  ::close(fd);
}

}  // namespace

void SystemArchive::save(const System& system, const std::string& path) {
  const std::vector<std::uint8_t> bytes = serialize(system);
  // A name of its own per save, so that concurrent saves to one path do not share it.
  static std::atomic<unsigned long> saves{0};
  const std::string tmp =
      path + ".tmp-" + std::to_string(::getpid()) + "-" + std::to_string(saves++);
  errno = 0;
  std::FILE* f = std::fopen(tmp.c_str(), "wb");
  if (!f) {
    const int e = errno;
    throw ArchiveIoError(path + ": cannot write (" + std::strerror(e) + ")", e, path);
  }
  const std::size_t written = std::fwrite(bytes.data(), 1, bytes.size(), f);
  int e = written == bytes.size() ? 0 : (errno ? errno : EIO);
  if (std::fflush(f) != 0 && e == 0) e = errno ? errno : EIO;
  // On disk before the rename: otherwise a power loss can leave `path` naming an empty file.
  if (e == 0 && ::fsync(::fileno(f)) != 0) e = errno ? errno : EIO;
  if (std::fclose(f) != 0 && e == 0) e = errno ? errno : EIO;
  if (e == 0 && std::rename(tmp.c_str(), path.c_str()) != 0) e = errno ? errno : EIO;
  if (e != 0) {
    std::remove(tmp.c_str());
    throw ArchiveIoError(path + ": cannot write (" + std::strerror(e) + ")", e, path);
  }
  sync_directory_of(path);
}

std::unique_ptr<System> SystemArchive::load(const std::string& path) {
  errno = 0;
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) {
    const int e = errno;
    throw ArchiveIoError(path + ": cannot read (" + std::strerror(e) + ")", e, path);
  }
  std::vector<std::uint8_t> bytes;
  std::uint8_t chunk[1 << 16];
  int e = 0;
  while (true) {
    const std::size_t n = std::fread(chunk, 1, sizeof chunk, f);
    bytes.insert(bytes.end(), chunk, chunk + n);
    if (n < sizeof chunk) {
      if (std::ferror(f)) e = errno ? errno : EIO;
      break;
    }
  }
  std::fclose(f);
  if (e != 0) throw ArchiveIoError(path + ": cannot read (" + std::strerror(e) + ")", e, path);
  return deserialize(bytes.data(), bytes.size(), path);
}

}  // namespace motslam
