#pragma once

// System::save / load: the whole state of a System (its Config, the map, the tracker, the local
// mapper, the object map and engine, SORT, the static-object classifier and the trajectory
// records) in one versioned binary file, so that a system loaded from it continues with
// outputs identical to one that never stopped.
//
// File layout (archive.h's little-endian encoding):
//   "MOTSLAM\0"            8 bytes, the magic
//   format version         uint32 (kFormatVersion)
//   file size              uint64, the whole file's length (a truncated file is named so)
//   library version        string (motslam/version.h)
//   config                 every Config field as (name, type, value), read back by name
//   state                  the tables of frames' features, map points and keyframes (shared
//                          pointers become table indices), then each component's members
//   CRC-32                 uint32 of every byte before it
//
// Loading checks the magic, the version, the size and the checksum before parsing, builds a
// complete new System and only then hands it out: on any error nothing of it escapes.
// Grids (KeypointGrid) are rebuilt from the keypoints; descriptors and the grid stay shared
// between copies of one frame as in the running system.

#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "motslam/io/archive.h"
#include "motslam/io/config_codec.h"
#include "motslam/config.h"
#include "motslam/system.h"

namespace motslam {

/// A file that cannot be opened, read or written; `error_number` is the errno (0 unknown).
class ArchiveIoError : public std::runtime_error {
 public:
  ArchiveIoError(const std::string& message, int error_number, std::string path)
      : std::runtime_error(message), error_number_(error_number), path_(std::move(path)) {}
  int error_number() const { return error_number_; }
  const std::string& path() const { return path_; }

 private:
  int error_number_;
  std::string path_;
};

class SystemArchive {
 public:
  /// 2: adds the object tracker's standing-object history (1 is refused).
  static constexpr std::uint32_t kFormatVersion = 2;
  static constexpr char kMagic[8] = {'M', 'O', 'T', 'S', 'L', 'A', 'M', '\0'};

  /// The file's bytes for the system's current state (waits for a running step).
  static std::vector<std::uint8_t> serialize(const System& system);
  /// A new System from serialize()'s bytes. Throws ArchiveError (a std::invalid_argument)
  /// naming `name` and what is wrong: "not a motslam map file", "format version N, this build
  /// reads 2", truncated, checksum mismatch, or inconsistent content.
  static std::unique_ptr<System> deserialize(const std::uint8_t* data, std::size_t size,
                                             const std::string& name = "<memory>");

  /// Writes the state to `path` (through a temporary file `path`.tmp-PID-N, renamed over
  /// `path`, so an interrupted save never leaves a half-written file there). Throws
  /// ArchiveIoError when the file cannot be written.
  static void save(const System& system, const std::string& path);
  /// Reads `path`: ArchiveIoError when it cannot be read, ArchiveError as deserialize.
  static std::unique_ptr<System> load(const std::string& path);

 private:
  struct Saver;
  struct Loader;
};

}  // namespace motslam
