// The pybind11 module: each area registers itself through a Bind* function.
#include <pybind11/pybind11.h>

#include "bindings.h"
#include "motslam/version.h"

PYBIND11_MODULE(_core, m) {
  m.doc() = "motslam C++ engine";
  m.attr("__version__") = motslam::version();
  motslam::bindings::BindGeometry(m);
  motslam::bindings::BindCamera(m);
  motslam::bindings::BindFeatures(m);
  motslam::bindings::BindOptimization(m);
  motslam::bindings::BindMot(m);
  motslam::bindings::BindSystem(m);
}
