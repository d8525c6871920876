#pragma once

// Config in an archive: every setting as (key, type, value), from the field table of config.h,
// so that a file written by an older build with fewer settings still reads (absent settings
// keep their defaults) and a renamed or unknown setting is named in the error.

#include "motslam/config.h"
#include "motslam/io/archive.h"

namespace motslam {

/// Writes every scalar setting by its key ("orb.n_features"), then the camera ("camera.fx",
/// ...) and the mode.
void write_config(ArchiveWriter& w, const Config& config);

/// Reads write_config's entries in any order. Throws ArchiveError for a setting that is
/// repeated, unknown, of another type or out of its type's range, or for a bad camera or mode;
/// the range rules of Config::check are the caller's to apply.
Config read_config(ArchiveReader& r);

}  // namespace motslam
