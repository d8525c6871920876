#include <optional>

#include "motslam/io/archive.h"
#include "motslam/objects/object_tracker.h"

namespace motslam {

void ObjectFrameResult::save(ArchiveWriter& w) const {
  w.boolean(detected);
  for (const std::optional<SE3>* T : {&T_wo_detection, &T_co_detection, &T_wo_output}) {
    w.boolean(T->has_value());
    if (*T) w.se3(**T);
  }
  w.size(inliers.size());
  for (const auto& [point_id, keypoint] : inliers) {
    w.i64(point_id);
    w.i32(keypoint);
  }
  w.i32(num_matches);
}

ObjectFrameResult ObjectFrameResult::load(ArchiveReader& r) {
  ObjectFrameResult res;
  res.detected = r.boolean("object result");
  for (std::optional<SE3>* T : {&res.T_wo_detection, &res.T_co_detection, &res.T_wo_output}) {
    if (r.boolean("object result")) *T = r.se3("object result pose");
  }
  const std::size_t n = r.count("object result inliers", 12);
  res.inliers.reserve(n);
  for (std::size_t k = 0; k < n; ++k) {
    const long point_id = r.i64("object result inliers");
    res.inliers.emplace_back(point_id, r.i32("object result inliers"));
  }
  res.num_matches = r.i32("object result");
  return res;
}

void ObjectTracker::save(ArchiveWriter& w) const {
  w.size(results_.size());
  for (const auto& [id, res] : results_) {
    w.i32(id);
    res.save(w);
  }
  w.bools(smooth_);
  w.int_set(velocity_known_);
  w.i64(frame_id_);
  w.i32(created_points_);
  standing_.save(w);
}

void ObjectTracker::load(ArchiveReader& r) {
  results_.clear();
  const std::size_t n = r.count("object results", 10);
  for (std::size_t k = 0; k < n; ++k) {
    const int id = r.i32("object result");
    if (!results_.emplace(id, ObjectFrameResult::load(r)).second) {
      r.fail("object results", "repeated id");
    }
  }
  smooth_ = r.bools("object tracker smooth flags");
  velocity_known_ = r.int_set("object tracker velocities");
  frame_id_ = r.i64("object tracker");
  created_points_ = r.i32("object tracker");
  standing_.load(r);
}

}  // namespace motslam
