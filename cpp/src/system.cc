#include "motslam/system.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <set>
#include <stdexcept>
#include <string>

#include "motslam/geometry/box3d.h"
#include "motslam/io/archive.h"
#include "motslam/map/archive_refs.h"
#include "motslam/objects/object_classes.h"
#include "motslam/objects/keypoint_labels.h"

namespace motslam {

namespace {

const Config& checked(const Config& config) {
  config.check();
  return config;
}

// Milliseconds on the steady clock, for StepTimings: lap() since the previous lap, elapsed()
// since construction.
class StageClock {
 public:
  double lap() {
    const auto now = Clock::now();
    const double ms = milliseconds(now - last_);
    last_ = now;
    return ms;
  }
  double elapsed() const { return milliseconds(Clock::now() - start_); }

 private:
  using Clock = std::chrono::steady_clock;
  static double milliseconds(Clock::duration d) {
    return std::chrono::duration<double, std::milli>(d).count();
  }
  Clock::time_point start_ = Clock::now();
  Clock::time_point last_ = start_;
};

}  // namespace

System::System(const Config& config)
    : config_(checked(config)),
      extractor_(config.orb),
      map_(std::make_unique<Map>(config.covisibility_min_weight)),
      object_map_(std::make_unique<ObjectMap>()),
      tracker_(std::make_unique<Tracker>(config, *map_)),
      object_tracker_(std::make_unique<ObjectTracker>(config, *object_map_)),
      mapper_(std::make_unique<LocalMapper>(config, *map_, object_map_.get())),
      sort_(config.sort, sort_high_score(config)),
      world3d_(world3d_options(config)),
      static_objects_(static_object_options(config)) {
  if (config_.mapping == Mapping::kThread) {
    mapping_ = std::make_unique<MappingThread>(*mapper_, map_mutex_);
  }
}

System::~System() {
  // A running BA is aborted and the thread joined before the map it works on goes.
  if (mapping_) mapping_->stop();
}

std::unique_lock<std::mutex> System::hold_steps() const {
  std::unique_lock<std::mutex> lock(mutex_);
  // No step runs now, so no keyframe is queued while the mapper drains the queue.
  if (mapping_) mapping_->wait_idle();
  return lock;
}

bool System::static_objects_on() const {
  return config_.mode == Mode::kMotslam && config_.object_states &&
         config_.static_object_max_speed > 0.0;
}

std::string pose_source_name(ObjectPoseSource source) {
  switch (source) {
    case ObjectPoseSource::kNone:
      return "none";
    case ObjectPoseSource::kDetection:
      return "detection";
    case ObjectPoseSource::kPoints:
      return "points";
    case ObjectPoseSource::kPredicted:
      return "predicted";
    case ObjectPoseSource::kOptimized:
      return "optimized";
  }
  return "none";
}

namespace {

[[noreturn]] void reject(const std::string& field, const std::string& message) {
  throw std::invalid_argument(field + ": expected " + message);
}

template <typename Row>
std::string row_text(const Row& row) {
  std::string s = "[";
  for (Eigen::Index j = 0; j < row.size(); ++j) {
    if (j > 0) s += ", ";
    s += number_text(row(j));
  }
  return s + "]";
}

std::string shape_text(const cv::Mat& m) {
  std::string s = "(" + std::to_string(m.rows) + ", " + std::to_string(m.cols);
  if (m.channels() > 1) s += ", " + std::to_string(m.channels());
  return s + ")";
}

// Pixel index ranges [u0, u1) x [v0, v1) of box k grown by the mask margin, clipped to w x h.
std::array<int, 4> grown_box(const Eigen::Vector4d& b, int w, int h) {
  const double mx = std::max(kMaskBoxMargin * (b(2) - b(0)), kMaskBoxMinMarginPx);
  const double my = std::max(kMaskBoxMargin * (b(3) - b(1)), kMaskBoxMinMarginPx);
  auto clip = [](double x, int hi) { return static_cast<int>(std::clamp(x, 0.0, double(hi))); };
  return {clip(std::floor(b(0) - mx), w), clip(std::ceil(b(2) + mx) + 1, w),
          clip(std::floor(b(1) - my), h), clip(std::ceil(b(3) + my) + 1, h)};
}

void check_masks(const Detections& d, int w, int h) {
  const cv::Mat& map = d.instance_map;
  const int n = d.size();
  const std::string hw = std::to_string(h) + ", " + std::to_string(w);
  if (map.type() != CV_32SC1 || map.cols != w || map.rows != h) {
    reject("detections.masks", "an instance map of shape (" + hw + ") (the image's), got " +
                                   shape_text(map));
  }
  double lo = 0.0, hi = 0.0;
  cv::minMaxLoc(map, &lo, &hi);
  if (lo < 0.0 || hi > n) {
    reject("detections.masks", "values 0..N = 0.." + std::to_string(n) +
                                   " (k + 1 marks detection k), got values " +
                                   std::to_string(static_cast<long>(lo)) + ".." +
                                   std::to_string(static_cast<long>(hi)));
  }
  // One pass: every mask's pixel count, and how many of them lie in its grown box.
  std::vector<std::array<int, 4>> boxes(static_cast<size_t>(n));
  for (int k = 0; k < n; ++k) boxes[k] = grown_box(d.boxes.row(k).transpose(), w, h);
  std::vector<long> total(static_cast<size_t>(n) + 1, 0), inside(static_cast<size_t>(n) + 1, 0);
  for (int v = 0; v < h; ++v) {
    const std::int32_t* row = map.ptr<std::int32_t>(v);
    for (int u = 0; u < w; ++u) {
      const std::int32_t x = row[u];
      if (x == 0) continue;
      ++total[x];
      const auto& g = boxes[static_cast<size_t>(x) - 1];
      if (u >= g[0] && u < g[1] && v >= g[2] && v < g[3]) ++inside[x];
    }
  }
  for (int k = 0; k < n; ++k) {
    const long t = total[k + 1], in = inside[k + 1];
    if (t > 0 && (in == 0 || t - in > kMaskMaxOutside * t)) {
      reject("detections.masks",
             "mask " + std::to_string(k) + " to lie in its box detections.boxes[" +
                 std::to_string(k) + "] (grown by " +
                 std::to_string(static_cast<int>(kMaskBoxMargin * 100)) + "%, at least " +
                 std::to_string(static_cast<int>(kMaskBoxMinMarginPx)) + " px), got " +
                 std::to_string(t - in) + " of its " + std::to_string(t) + " pixels outside");
    }
  }
}

// A confirmed track the detector missed in this frame, matched at least twice before and
// missed for at most `max_missed` frames, with a usable predicted box. It keeps its box's
// keypoints out of the background (missed_track_frames) and may be reported
// (report_missed_frames).
bool missed_track_alive(const Track& t, int max_missed) {
  return t.detection_index < 0 && t.confirmed && t.hits >= 2 &&
         t.time_since_update <= max_missed && t.box.allFinite() && t.box(2) > t.box(0) &&
         t.box(3) > t.box(1);
}

// The rows `index` of `all` (the detections kept by the score filter).
SortTracker::Boxes rows_of(const SortTracker::Boxes& all, const std::vector<int>& index) {
  SortTracker::Boxes out(static_cast<Eigen::Index>(index.size()), 4);
  for (size_t j = 0; j < index.size(); ++j) {
    out.row(static_cast<Eigen::Index>(j)) = all.row(index[j]);
  }
  return out;
}

}  // namespace

void check_frame_input(const FrameInput& input, const PinholeCamera& camera) {
  const int w = camera.width(), h = camera.height();
  const std::string hw = std::to_string(h) + ", " + std::to_string(w);
  const cv::Mat& image = input.image;
  if (image.empty() || (image.type() != CV_8UC1 && image.type() != CV_8UC3) ||
      image.cols != w || image.rows != h) {
    reject("image", "a uint8 array of shape (" + hw + ") or (" + hw +
                        ", 3) (the camera's size), got " +
                        (image.depth() == CV_8U ? "shape " + shape_text(image)
                                                : std::string("another type")));
  }
  if (!input.depth.empty() &&
      (input.depth.type() != CV_32FC1 || input.depth.cols != w || input.depth.rows != h)) {
    reject("depth", "None or a float array of shape (" + hw + ") (the image's), got shape " +
                        shape_text(input.depth));
  }
  if (!std::isfinite(input.timestamp)) {
    reject("timestamp", "a finite number of seconds, got " + number_text(input.timestamp));
  }
  const Detections& d = input.detections;
  const int n = d.size();
  auto rows = [&](const char* field, Eigen::Index rows, const char* shape) {
    if (rows != n) {
      reject(field, std::string("shape ") + shape + " with N = " + std::to_string(n) +
                        " (one per box), got " + std::to_string(rows) + " rows");
    }
  };
  rows("detections.scores", d.scores.size(), "(N,)");
  rows("detections.labels", d.labels.size(), "(N,)");
  rows("detections.boxes3d", d.boxes3d.rows(), "(N, 7)");
  for (int k = 0; k < n; ++k) {
    const auto b = d.boxes.row(k);
    if (!b.allFinite()) {
      reject("detections.boxes", "finite x1 y1 x2 y2, got row " + std::to_string(k) + " = " +
                                     row_text(b));
    }
    if (!(b(0) < b(2) && b(1) < b(3))) {
      reject("detections.boxes", "x1 < x2 and y1 < y2 (x1 y1 x2 y2 pixels), got row " +
                                     std::to_string(k) + " = " + row_text(b));
    }
    if (!(b(2) >= 0.0 && b(0) <= w && b(3) >= 0.0 && b(1) <= h)) {
      reject("detections.boxes", "boxes that meet the image [0, " + std::to_string(w) +
                                     "] x [0, " + std::to_string(h) + "], got row " +
                                     std::to_string(k) + " = " + row_text(b));
    }
  }
  for (int k = 0; k < n; ++k) {
    if (!(d.scores(k) >= 0.0 && d.scores(k) <= 1.0)) {
      reject("detections.scores", "a real array in [0, 1], got " + number_text(d.scores(k)) +
                                      " at index " + std::to_string(k));
    }
  }
  for (int k = 0; k < n; ++k) {
    if (!is_object_class(d.labels(k))) {
      reject("detections.labels", "integer class ids (" + object_class_list() + "), got " +
                                      std::to_string(d.labels(k)) + " at index " +
                                      std::to_string(k));
    }
  }
  for (int k = 0; k < n; ++k) {
    const auto b = d.boxes3d.row(k);
    if (b.array().isNaN().all()) continue;
    if (!b.allFinite()) {
      reject("detections.boxes3d",
             "each row [x, y, z, h, w, l, ry] all finite or all NaN (no 3D box), got row " +
                 std::to_string(k) + " = " + row_text(b));
    }
    if (!(b(3) > 0.0 && b(4) > 0.0 && b(5) > 0.0)) {
      reject("detections.boxes3d", "positive dimensions h, w, l (columns 3..5), got row " +
                                       std::to_string(k) + " = " + row_text(b));
    }
  }
  if (!d.instance_map.empty()) check_masks(d, w, h);
}

void System::validate(const FrameInput& input) const {
  check_frame_input(input, config_.camera);
  if (!records_.empty() && !(input.timestamp > records_.back().timestamp)) {
    reject("timestamp", "a value greater than the previous frame's " +
                            number_text(records_.back().timestamp) + ", got " +
                            number_text(input.timestamp));
  }
}

std::optional<double> System::last_timestamp() const {
  const std::lock_guard<std::mutex> lock(mutex_);
  if (records_.empty()) return std::nullopt;
  return records_.back().timestamp;
}

StepResult System::step(const FrameInput& input) {
  const std::lock_guard<std::mutex> lock(mutex_);
  StepResult out;
  StepTimings& ms = out.timings;
  const StageClock start;
  StageClock clock;
  validate(input);
  ms.validation = clock.lap();
  const cv::Mat depth = config_.mode == Mode::kMono ? cv::Mat() : input.depth;
  Frame frame(next_frame_id_, input.timestamp, input.image, depth, extractor_, config_.camera,
              config_.min_depth, config_.max_depth);
  ++next_frame_id_;
  detections_.assign(1, input.detections);
  ms.extraction = clock.lap();

  std::vector<ObjectMeasurement> measurements;
  if (config_.mode == Mode::kMotslam) track_objects(input.detections, frame, out, measurements);
  ms.mot = clock.lap();
  // From the camera tracking on, the step reads and writes the map and the objects: the map
  // lock, which the mapping thread holds except during its solves (uncontended inline).
  const std::lock_guard<std::mutex> map_lock(map_mutex_);
  ms.map_wait = clock.lap();
  MapperStatus mapper_status;
  if (mapping_) mapper_status = mapping_->status();
  const TrackResult tr = tracker_->track(frame, mapping_ ? &mapper_status : nullptr);
  ms.tracking = clock.lap();
  // Objects are outputs (and inputs of the object BA): they follow the camera pose and never
  // touch the camera tracking.
  const bool objects_on = config_.mode == Mode::kMotslam && config_.object_states;
  if (objects_on) {
    if (tr.state == TrackingState::kNewMap) {
      object_map_->reset();
      object_tracker_->reset();
      static_objects_.clear();
    }
    if (tr.state != TrackingState::kInitializing) {
      object_tracker_->track(frame, depth, measurements);
      if (tr.new_keyframe) object_tracker_->process_keyframe(*tr.new_keyframe);
    }
  }
  ms.objects = clock.lap();
  if (mapping_) {
    // The mapper takes the keyframe once this step releases the map lock.
    if (tr.new_keyframe) {
      mapping_->insert(tr.new_keyframe);
    } else if (tr.interrupt_mapper) {
      mapping_->interrupt();
    }
  } else if (tr.new_keyframe) {
    mapper_->process(tr.new_keyframe);
  }
  ms.mapping = clock.lap();
  if (objects_on) {
    // A lost frame's pose is a prediction: the object centres of it would be too.
    if (static_objects_on() && tr.state != TrackingState::kInitializing &&
        tr.state != TrackingState::kLost) {
      update_static_objects(frame, measurements);
    }
    // The reported poses, with the frame's final camera pose (a keyframe's moved in its BA).
    const SE3 T_cw_final = tr.new_keyframe ? tr.new_keyframe->T_cw() : frame.T_cw();
    if (tr.state != TrackingState::kInitializing) object_tracker_->fuse_outputs(T_cw_final);
    fill_object_states(out, T_cw_final.inverse());
  }
  ms.objects += clock.lap();
  if (config_.mode == Mode::kMotslam && config_.association == Association::kWorld3d) {
    if (tr.state == TrackingState::kNewMap) world3d_.forget_world();
    if (tr.state != TrackingState::kInitializing) {
      std::map<int, World3dStateEstimate> states;
      if (objects_on && config_.world3d_state_feedback && !records_.empty()) {
        states = world3d_state_estimates(input.timestamp - records_.back().timestamp);
      }
      world3d_.fuse((tr.new_keyframe ? tr.new_keyframe->T_cw() : frame.T_cw()).inverse(), states);
    }
  }
  ms.mot += clock.lap();  // the world3d filters' update with the final pose

  out.frame_id = frame.id();
  out.state = tr.state;
  out.tracking_state = tracking_state_name(tr.state);
  out.num_tracked = tr.num_tracked;
  out.is_keyframe = tr.new_keyframe != nullptr;
  // A keyframe's pose may have moved in its own local BA.
  const SE3 T_cw = tr.new_keyframe ? tr.new_keyframe->T_cw() : frame.T_cw();
  out.T_wc = T_cw.inverse();

  FrameRecord rec{input.timestamp, out.T_wc, nullptr, SE3()};
  if (tr.state != TrackingState::kInitializing) {
    rec.reference = tr.new_keyframe ? tr.new_keyframe : tracker_->reference_keyframe();
    if (rec.reference) rec.T_cr = T_cw * rec.reference->T_cw().inverse();
  }
  records_.push_back(rec);
  // Monocular initialisation: the earlier reference frame becomes the first keyframe (the
  // world frame); its record, made while initialising, now has a pose.
  if (tr.initial_keyframe) {
    const long id = tr.initial_keyframe->frame_id();
    if (id >= 0 && id < static_cast<long>(records_.size())) {
      records_[id].reference = tr.initial_keyframe;
      records_[id].T_cr = SE3();
      records_[id].T_wc = tr.initial_keyframe->T_cw().inverse();
    }
  }
  ms.total = clock.elapsed();
  return out;
}

void System::fill_object_states(StepResult& out, const SE3& T_wc) const {
  for (TrackedObject& t : out.objects) {
    if (!t.confirmed) {
      fill_from_detection(t, T_wc);
      continue;
    }
    const ObjectState* o = object_map_->find(t.track_id);
    if (!o) continue;
    t.has_pose = o->has_pose;
    if (o->has_pose) t.T_wo = o->T_wo;
    // Fused with this frame's detection (ObjectTracker::fuse_outputs), when it was.
    if (o->has_pose && o->frame_id == object_tracker_->last_frame_id()) {
      if (const SE3* fused = object_tracker_->fused_output(t.track_id)) t.T_wo = *fused;
    }
    t.dims = o->dims;
    t.velocity = o->has_pose ? o->linear_velocity_w() : Eigen::Vector3d::Zero();
    t.pose_source = o->source;
    t.num_points = o->num_tracked_points;
  }
  out.num_object_points = object_map_->num_points();
}

std::map<int, World3dStateEstimate> System::world3d_state_estimates(double frame_dt) const {
  std::map<int, World3dStateEstimate> out;
  const long frame_id = object_tracker_->last_frame_id();
  for (const auto& [track_id, o] : object_map_->objects()) {
    if (!o.has_pose || o.frame_id != frame_id || !o.dims.allFinite() || !(o.dims.minCoeff() > 0)) {
      continue;
    }
    const SE3* fused = object_tracker_->fused_output(track_id);
    const bool from_points =
        o.source == ObjectPoseSource::kPoints || o.source == ObjectPoseSource::kOptimized;
    // A detection-posed object is fed back only when its standing-fused centre is reported.
    if (!from_points && !fused) continue;
    World3dStateEstimate e;
    e.box = world_box_of_pose(fused ? *fused : o.T_wo, o.dims);
    if (!from_points) {
      e.velocity = Eigen::Vector3d::Zero();  // reported as standing still
    } else if (frame_dt > 0.0 && object_tracker_->velocity_known(track_id)) {
      e.velocity = o.linear_velocity_w() * frame_dt;
    }
    out.emplace(track_id, e);
  }
  return out;
}

void System::fill_from_detection(TrackedObject& t, const SE3& T_wc) const {
  // A tentative track has no state yet: its detection's 3D box, if any, is all there is.
  if (t.detection_index < 0) return;
  const Detections& d = detections_.back();
  if (t.detection_index >= d.boxes3d.rows()) return;
  const Eigen::Matrix<double, 1, 7> row = d.boxes3d.row(t.detection_index);
  if (!row.allFinite()) return;
  const Box3d box = Box3d::from_vector(row.transpose());
  t.has_pose = true;
  t.T_wo = T_wc * box.pose();
  t.dims = box.dims();
  t.pose_source = ObjectPoseSource::kDetection;
}

void System::update_static_objects(const Frame& frame,
                                   const std::vector<ObjectMeasurement>& measurements) {
  // Only poses measured from the object's own points (or refined by the object BA) say where it
  // is; a 3D detection's pose is too noisy and a prediction would repeat the velocity.
  const SE3 T_wc = frame.T_cw().inverse();
  const Eigen::Vector3d camera_w = T_wc.translation();
  std::set<int> live;
  for (const ObjectMeasurement& m : measurements) {
    live.insert(m.track_id);
    const ObjectState* o = object_map_->find(m.track_id);
    if (!o || !o->has_pose || o->frame_id != frame.id()) continue;
    if (o->source != ObjectPoseSource::kPoints && o->source != ObjectPoseSource::kOptimized) {
      continue;
    }
    static_objects_.add(m.track_id, frame.timestamp(), o->T_wo.translation(), camera_w);
  }
  static_objects_.retain(live);
}

void System::track_objects(const Detections& d, Frame& frame, StepResult& out,
                           std::vector<ObjectMeasurement>& measurements) {
  const bool world3d = config_.association == Association::kWorld3d;
  const double min_score = std::min(world3d ? config_.world3d_low_score : config_.sort_low_score,
                                    config_.min_detection_score);
  std::vector<int> kept;  // boxes are valid (check_frame_input)
  for (int k = 0; k < d.size(); ++k) {
    if (d.scores(k) >= min_score) kept.push_back(k);
  }
  const int nk = static_cast<int>(kept.size());
  SortTracker::Boxes boxes = rows_of(d.boxes, kept);
  Eigen::VectorXd scores(nk);
  Eigen::VectorXi labels(nk);
  for (int j = 0; j < nk; ++j) {
    scores(j) = d.scores(kept[j]);
    labels(j) = d.labels(kept[j]);
  }
  std::vector<Track> tracks;
  if (world3d) {
    World3dDetections wd;
    wd.boxes = boxes;
    wd.scores = scores;
    wd.labels = labels;
    wd.boxes3d.resize(nk, 7);
    for (int j = 0; j < nk; ++j) wd.boxes3d.row(j) = d.boxes3d.row(kept[j]);
    // The camera is tracked after its keypoints are labelled: its predicted pose places this
    // frame's 3D boxes for the matching; fuse() redoes it with the final pose.
    const std::optional<SE3> T_cw = tracker_->predicted_T_cw();
    tracks = world3d_.update(wd, T_cw ? T_cw->inverse() : SE3());
  } else {
    tracks = sort_.update(boxes, scores, labels);
  }
  // Low-score detections that extend no track are dropped, as if the tracker never saw them.
  std::vector<int> index(kept.size(), -1);
  for (const Track& t : tracks) {
    if (t.detection_index >= 0) index[static_cast<size_t>(t.detection_index)] = 0;
  }
  std::vector<int> used;
  for (size_t j = 0; j < kept.size(); ++j) {
    if (index[j] == 0 || d.scores(kept[j]) >= config_.min_detection_score) {
      index[j] = static_cast<int>(used.size());
      used.push_back(kept[j]);
    }
  }
  for (Track& t : tracks) {
    if (t.detection_index >= 0) t.detection_index = index[static_cast<size_t>(t.detection_index)];
  }
  if (used.size() != kept.size()) {
    kept = used;
    boxes = rows_of(d.boxes, kept);
  }
  const int n = static_cast<int>(kept.size());
  measurements.clear();
  for (const Track& t : tracks) {
    ObjectMeasurement m;
    m.track_id = t.track_id;
    m.label = t.label;
    m.confirmed = t.confirmed;
    m.detected = t.detection_index >= 0;
    if (m.detected) {
      const auto row = d.boxes3d.row(kept[static_cast<size_t>(t.detection_index)]);
      if (row.allFinite()) m.box3d = row.transpose();
    }
    measurements.push_back(m);
  }
  // Objects found static over the frames before this one.
  const bool statics_on = static_objects_on();
  std::set<int> static_ids;
  if (statics_on) {
    for (const Track& t : tracks) {
      if (t.confirmed && static_objects_.is_static(t.track_id)) static_ids.insert(t.track_id);
    }
  }
  for (const Track& t : tracks) {
    if (t.detection_index < 0 ? !missed_track_alive(t, config_.report_missed_frames)
                              : !t.confirmed && !config_.report_tentative_objects) {
      continue;
    }
    TrackedObject o;
    o.confirmed = t.confirmed;
    o.is_static = static_ids.count(t.track_id) > 0;
    o.track_id = t.track_id;
    o.label = t.label;
    o.score = t.score;
    o.box = t.box;
    o.detection_index =
        t.detection_index < 0 ? -1 : kept[static_cast<size_t>(t.detection_index)];
    out.objects.push_back(o);
  }
  // A detector misses objects for runs of frames: a confirmed track missed for at most
  // missed_track_frames frames (and matched at least twice before) keeps its predicted box's
  // keypoints out of the background.
  SortTracker::Boxes missed_boxes(0, 4);
  std::vector<int> missed_ids;
  for (const Track& t : tracks) {
    if (!missed_track_alive(t, config_.missed_track_frames)) continue;
    missed_boxes.conservativeResize(missed_boxes.rows() + 1, 4);
    missed_boxes.row(missed_boxes.rows() - 1) = t.box.transpose();
    missed_ids.push_back(t.track_id);
  }
  std::vector<int> keypoint_labels(static_cast<size_t>(frame.size()), kBackgroundLabel);
  if (n > 0) keypoint_labels = label_detections(d, kept, boxes, tracks, frame);
  if (!missed_ids.empty()) {
    const std::vector<int> in_missed = label_keypoints_in_boxes(
        frame.keypoints(), missed_boxes, missed_ids, static_cast<double>(config_.mask_margin_px));
    for (size_t i = 0; i < keypoint_labels.size(); ++i) {
      if (keypoint_labels[i] == kBackgroundLabel) keypoint_labels[i] = in_missed[i];
    }
  }
  for (int i = 0; i < frame.size(); ++i) {
    const int label = keypoint_labels[static_cast<size_t>(i)];
    frame.set_label(i, label);
    if (label == kBackgroundLabel) continue;
    ++out.num_object_keypoints;
    // A static object keeps its label (its own tracking uses it) and serves the background
    // too; this covers the missed-track boxes of a static object as well.
    if (label > 0 && static_ids.count(label)) {
      frame.set_static_object(i, true);
      ++out.num_static_object_keypoints;
    }
  }
}

std::vector<int> System::label_detections(const Detections& d, const std::vector<int>& kept,
                                          const SortTracker::Boxes& boxes,
                                          const std::vector<Track>& tracks,
                                          const Frame& frame) const {
  const int n = static_cast<int>(kept.size());
  // Per kept detection: its confirmed track id, or kUnconfirmedLabel.
  std::vector<int> ids = detection_track_ids(tracks, n);
  for (int& id : ids) {
    if (id <= 0) id = kUnconfirmedLabel;
  }
  if (!d.instance_map.empty()) {
    // The instance map names every input detection (k + 1); keep the kept ones (j + 1).
    cv::Mat map = d.instance_map;
    if (n != d.size()) {
      std::vector<std::int32_t> lut(static_cast<size_t>(d.size()) + 1, 0);
      for (int j = 0; j < n; ++j) lut[static_cast<size_t>(kept[j]) + 1] = j + 1;
      map = cv::Mat(d.instance_map.size(), CV_32SC1);
      for (int v = 0; v < map.rows; ++v) {
        const std::int32_t* src = d.instance_map.ptr<std::int32_t>(v);
        std::int32_t* dst = map.ptr<std::int32_t>(v);
        for (int u = 0; u < map.cols; ++u) {
          const std::int32_t x = src[u];
          dst[u] = (x > 0 && x <= d.size()) ? lut[static_cast<size_t>(x)] : 0;
        }
      }
    }
    return label_keypoints(frame.keypoints(), map, ids, config_.mask_margin_px);
  }
  return label_keypoints_in_boxes(frame.keypoints(), boxes, ids,
                                  static_cast<double>(config_.mask_margin_px));
}

std::vector<double> System::timestamps() const {
  const std::unique_lock<std::mutex> lock = hold_steps();
  std::vector<double> t;
  t.reserve(records_.size());
  for (const auto& r : records_) {
    if (r.reference) t.push_back(r.timestamp);
  }
  return t;
}

std::vector<SE3> System::trajectory() const {
  const std::unique_lock<std::mutex> lock = hold_steps();
  std::vector<SE3> out;
  out.reserve(records_.size());
  for (const auto& r : records_) {
    if (r.reference) out.push_back((r.T_cr * r.reference->T_cw()).inverse());
  }
  return out;
}

std::vector<Eigen::Vector3d> System::map_points() const {
  const std::unique_lock<std::mutex> lock = hold_steps();
  std::vector<Eigen::Vector3d> out;
  out.reserve(map_->points().size());
  for (const auto& [id, mp] : map_->points()) out.push_back(mp->p_w());
  return out;
}

std::vector<long> System::keyframe_ids() const {
  const std::unique_lock<std::mutex> lock = hold_steps();
  std::vector<long> out;
  for (const auto& [id, kf] : map_->keyframes()) out.push_back(id);
  return out;
}

int System::num_map_points() const {
  const std::unique_lock<std::mutex> lock = hold_steps();
  return map_->num_points();
}

int System::num_keyframes() const {
  const std::unique_lock<std::mutex> lock = hold_steps();
  return map_->num_keyframes();
}

LocalMappingStats System::last_mapping_stats() const {
  if (mapping_) return mapping_->last_stats();
  const std::lock_guard<std::mutex> lock(mutex_);
  return mapper_->last_stats();
}

MappingThreadStats System::mapping_thread_stats() const {
  return mapping_ ? mapping_->stats() : MappingThreadStats();
}

std::vector<long> System::keyframe_frame_ids() const {
  const std::unique_lock<std::mutex> lock = hold_steps();
  std::vector<long> out;
  for (const auto& [id, kf] : map_->keyframes()) out.push_back(kf->frame_id());
  return out;
}

// --- archive ---

void Detections::save(ArchiveWriter& w) const {
  w.matrix(boxes);
  w.matrix(scores);
  w.matrix(labels);
  w.mat(instance_map);
  w.matrix(boxes3d);
}

Detections Detections::load(ArchiveReader& r) {
  Detections d;
  d.boxes = r.matrix<decltype(d.boxes)>("detection boxes");
  d.scores = r.matrix<Eigen::VectorXd>("detection scores");
  d.labels = r.matrix<Eigen::VectorXi>("detection labels");
  d.instance_map = r.mat("detection instance map");
  d.boxes3d = r.matrix<decltype(d.boxes3d)>("detection 3D boxes");
  return d;
}

void System::FrameRecord::save(ArchiveWriter& w, ArchiveSaveRefs& refs) const {
  w.f64(timestamp);
  w.se3(T_wc);
  refs.write(w, reference);
  w.se3(T_cr);
}

System::FrameRecord System::FrameRecord::load(ArchiveReader& r, const ArchiveLoadRefs& refs) {
  FrameRecord rec{0.0, SE3(), nullptr, SE3()};
  rec.timestamp = r.f64("trajectory record");
  rec.T_wc = r.se3("trajectory record");
  rec.reference = refs.keyframe(r, "trajectory record");
  rec.T_cr = r.se3("trajectory record");
  return rec;
}

void System::save(SystemPart part, ArchiveWriter& w, ArchiveSaveRefs& refs) const {
  switch (part) {
    case SystemPart::kMap:
      map_->save(w, refs);
      return;
    case SystemPart::kTracker:
      tracker_->save(w, refs);
      return;
    case SystemPart::kLocalMapper:
      mapper_->save(w, refs);
      return;
    case SystemPart::kObjectMap:
      object_map_->save(w);
      return;
    case SystemPart::kObjectTracker:
      object_tracker_->save(w);
      return;
    case SystemPart::kSort:
      sort_.save(w);
      // Only a world3d system writes its tracker, so a sort2d file is as before.
      if (config_.association == Association::kWorld3d) world3d_.save(w);
      return;
    case SystemPart::kStaticObjects:
      static_objects_.save(w);
      return;
    case SystemPart::kRecords:
      w.size(records_.size());
      for (const FrameRecord& rec : records_) rec.save(w, refs);
      w.size(detections_.size());
      for (const Detections& d : detections_) d.save(w);
      w.i64(next_frame_id_);
      return;
  }
  throw std::invalid_argument("System::save: unknown part");
}

void System::load(SystemPart part, ArchiveReader& r, const ArchiveLoadRefs& refs) {
  switch (part) {
    case SystemPart::kMap:
      map_->load(r, refs);
      return;
    case SystemPart::kTracker:
      tracker_->load(r, refs);
      return;
    case SystemPart::kLocalMapper:
      mapper_->load(r, refs);
      return;
    case SystemPart::kObjectMap:
      object_map_->load(r);
      for (const auto& [track_id, object] : object_map_->objects()) {
        for (const auto& [id, p] : object.points) {
          check_observations(r, *map_, p->observations, "object point observations");
        }
      }
      return;
    case SystemPart::kObjectTracker:
      object_tracker_->load(r);
      return;
    case SystemPart::kSort:
      sort_.load(r);
      if (config_.association == Association::kWorld3d) world3d_.load(r);
      return;
    case SystemPart::kStaticObjects:
      static_objects_.load(r);
      return;
    case SystemPart::kRecords: {
      const std::size_t n = r.count("trajectory records", 8 + 56 + 8 + 56);
      records_.clear();
      records_.reserve(n);
      for (std::size_t k = 0; k < n; ++k) records_.push_back(FrameRecord::load(r, refs));
      const std::size_t nd = r.count("detections", 16);
      detections_.clear();
      for (std::size_t k = 0; k < nd; ++k) detections_.push_back(Detections::load(r));
      next_frame_id_ = r.i64("system");
      return;
    }
  }
  throw std::invalid_argument("System::load: unknown part");
}

}  // namespace motslam
