#include "motslam/io/archive.h"
#include "motslam/objects/static_objects.h"
#include "timed_history_archive.h"

namespace motslam {

void StaticObjectClassifier::Sample::save(ArchiveWriter& w) const {
  w.f64(t);
  w.vector3(object);
  w.vector3(camera);
}

StaticObjectClassifier::Sample StaticObjectClassifier::Sample::load(ArchiveReader& r) {
  Sample s;
  s.t = r.f64("static-object sample");
  s.object = r.vector3("static-object sample");
  s.camera = r.vector3("static-object sample");
  return s;
}

void StaticObjectClassifier::save(ArchiveWriter& w) const { save_timed_histories(w, history_); }

void StaticObjectClassifier::load(ArchiveReader& r) {
  history_ = load_timed_histories<Sample>(r, "static-object history", "static-object samples");
}

}  // namespace motslam
