#include <string>

#include "motslam/io/archive.h"
#include "motslam/map/archive_refs.h"
#include "motslam/slam/tracker.h"

namespace motslam {

void Tracker::save(ArchiveWriter& w, ArchiveSaveRefs& refs) const {
  w.u8(static_cast<std::uint8_t>(state_));
  Frame::save_optional(w, refs, last_frame_);
  Frame::save_optional(w, refs, init_reference_);
  w.se3(init_reference_T_cw_);
  w.boolean(reinitializing_);
  w.se3(velocity_);
  w.boolean(has_velocity_);
  refs.write(w, reference_kf_);
  refs.write(w, local_keyframes_);
  refs.write(w, local_points_);
  refs.write(w, visible_points_);
  w.i64(search_stamp_);
  w.i64(last_keyframe_frame_id_);
  w.i64(last_relocalization_frame_id_);
  w.i32(lost_frames_);
  w.i32(inliers_);
  w.i32(last_inliers_);
}

void Tracker::load(ArchiveReader& r, const ArchiveLoadRefs& refs) {
  const std::uint8_t state = r.u8("tracker state");
  if (state > static_cast<std::uint8_t>(TrackingState::kNewMap)) {
    r.fail("tracker state", "unknown value " + std::to_string(state));
  }
  state_ = static_cast<TrackingState>(state);
  last_frame_ = Frame::load_optional(r, refs, "tracker last frame");
  init_reference_ = Frame::load_optional(r, refs, "tracker init reference");
  init_reference_T_cw_ = r.se3("tracker");
  reinitializing_ = r.boolean("tracker");
  velocity_ = r.se3("tracker velocity");
  has_velocity_ = r.boolean("tracker");
  reference_kf_ = refs.keyframe(r, "tracker reference keyframe");
  local_keyframes_ = refs.keyframes(r, "tracker local keyframes");
  local_points_ = refs.points(r, "tracker local points");
  visible_points_ = refs.points(r, "tracker visible points");
  search_stamp_ = r.i64("tracker");
  last_keyframe_frame_id_ = r.i64("tracker");
  last_relocalization_frame_id_ = r.i64("tracker");
  lost_frames_ = r.i32("tracker");
  inliers_ = r.i32("tracker");
  last_inliers_ = r.i32("tracker");
  if (state_ != TrackingState::kInitializing && !last_frame_) {
    r.fail("tracker", "a tracking state without a last frame");
  }
}

}  // namespace motslam
