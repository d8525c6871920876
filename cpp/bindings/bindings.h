#pragma once

#include <pybind11/pybind11.h>

namespace motslam::bindings {

// One function per area; each lives in its own bind_*.cc file.
void BindGeometry(pybind11::module_& m);  // SO3, SE3, Sim3
void BindCamera(pybind11::module_& m);    // PinholeCamera, KITTI boxes
void BindFeatures(pybind11::module_& m);  // OrbExtractor, descriptor matching
void BindOptimization(pybind11::module_& m);  // optimize_pose
void BindMot(pybind11::module_& m);           // linear_assignment, SortTracker, labels
void BindSystem(pybind11::module_& m);        // Config, System

}  // namespace motslam::bindings
