#include <utility>

#include "motslam/io/archive.h"
#include "motslam/map/archive_refs.h"
#include "motslam/map/keyframe.h"

namespace motslam {

void KeyFrame::save(ArchiveWriter& w, ArchiveSaveRefs& refs) const {
  w.i64(id_);
  w.i64(frame_id_);
  w.se3(T_cw_);
  Frame::save_optional(w, refs, frame_);
  w.long_int_map(covisibility_);
  w.boolean(bad_);
}

std::shared_ptr<KeyFrame> KeyFrame::load(ArchiveReader& r, const ArchiveLoadRefs& refs) {
  const long id = r.i64("keyframe");
  const long frame_id = r.i64("keyframe");
  const SE3 T_cw = r.se3("keyframe pose");
  std::optional<Frame> frame = Frame::load_optional(r, refs, "keyframe frame");
  auto kf = std::make_shared<KeyFrame>(KeyFrame(id, frame_id, T_cw, std::move(frame)));
  kf->covisibility_ = r.long_int_map("keyframe covisibility");
  kf->bad_ = r.boolean("keyframe");
  return kf;
}

}  // namespace motslam
