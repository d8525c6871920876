#include "motslam/io/archive.h"
#include "motslam/objects/standing_object_fusion.h"
#include "timed_history_archive.h"

namespace motslam {

void StandingObjectFusion::Sample::save(ArchiveWriter& w) const {
  w.f64(t);
  w.vector3(centre);
  w.vector3(camera);
}

StandingObjectFusion::Sample StandingObjectFusion::Sample::load(ArchiveReader& r) {
  Sample s;
  s.t = r.f64("standing-object sample");
  s.centre = r.vector3("standing-object sample");
  s.camera = r.vector3("standing-object sample");
  return s;
}

void StandingObjectFusion::save(ArchiveWriter& w) const { save_timed_histories(w, history_); }

void StandingObjectFusion::load(ArchiveReader& r) {
  history_ = load_timed_histories<Sample>(r, "standing-object history", "standing-object samples");
}

}  // namespace motslam
