#pragma once

// MOTSLAM_VERSION comes from the build (CMakeLists.txt reads it from pyproject.toml), so the
// library and the Python package cannot disagree.
#ifndef MOTSLAM_VERSION
#error "MOTSLAM_VERSION is defined by the build (CMakeLists.txt)"
#endif

namespace motslam {

/// Library version, the Python package's version.
inline const char* version() { return MOTSLAM_VERSION; }

}  // namespace motslam
