#pragma once

// System::save / load: the whole state of a System (its Config, the map, the tracker, the local
// mapper, the object map and engine, SORT, the static-object classifier and the trajectory
// records) in one versioned binary file, so that a system loaded from it continues with
// outputs identical to one that never stopped. Each class writes its own members (its save /
// load); this file holds what is the file's: the header, the sections and their order, the
// checksums, the errors' naming and the atomic file I/O.
//
// File layout (archive.h's little-endian encoding), version 3:
//   "MOTSLAM\0"            8 bytes, the magic
//   format version         uint32 (kFormatVersion)
//   file size              uint64, the whole file's length (a truncated file is named so)
//   library version        string (motslam/version.h)
//   sections, each         name (string), length (uint64), CRC-32 of its content (uint32),
//                          content; in this order:
//     "config"             every Config field as (name, type, value), read back by name
//     "frame features", "map points", "keyframes"
//                          the tables of shared objects (map/archive_refs.h): references to
//                          them elsewhere are their indices
//     "map", "tracker", "local mapper", "object map", "object tracker", "sort",
//     "static objects", "system"
//                          the System's parts (SystemPart), each its class's save
//   CRC-32                 uint32 of every byte before it
// Version 2 has the same header and the same contents in the same order, without the
// sections' names, lengths and checksums.
//
// Loading checks the magic, the version, the size and the file's checksum before parsing (a
// mismatch is then traced to the section whose own checksum fails), reads each section within
// its length and names it in any error, builds a complete new System and only then hands it
// out: on any error nothing of it escapes.

#include <cstddef>
#include <cstdint>
#include <memory>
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
  /// 2: adds the object tracker's standing-object history. 3: frames each section with its
  /// name, length and CRC-32. Versions 2 and 3 are read; 1 is refused.
  static constexpr std::uint32_t kFormatVersion = 3;
  static constexpr std::uint32_t kOldestFormatVersion = 2;
  static constexpr char kMagic[8] = {'M', 'O', 'T', 'S', 'L', 'A', 'M', '\0'};

  /// The file's bytes for the system's current state (waits for a running step).
  static std::vector<std::uint8_t> serialize(const System& system);
  /// A new System from serialize()'s bytes (or a version-2 file's). Throws ArchiveError (a
  /// std::invalid_argument) naming `name` and what is wrong: "not a motslam map file", "format
  /// version N, this build reads 3", truncated, checksum mismatch (in section "..."), or
  /// inconsistent content (section "...": ...).
  static std::unique_ptr<System> deserialize(const std::uint8_t* data, std::size_t size,
                                             const std::string& name = "<memory>");

  /// Writes the state to `path` (through a temporary file `path`.tmp-PID-N, renamed over
  /// `path`, so an interrupted save never leaves a half-written file there). Throws
  /// ArchiveIoError when the file cannot be written.
  static void save(const System& system, const std::string& path);
  /// Reads `path`: ArchiveIoError when it cannot be read, ArchiveError as deserialize.
  static std::unique_ptr<System> load(const std::string& path);
};

}  // namespace motslam
