#include "motslam/io/system_archive.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <iterator>
#include <mutex>
#include <optional>
#include <utility>

#include "motslam/map/archive_refs.h"
#include "motslam/version.h"

namespace motslam {

namespace {

constexpr std::size_t kMagicSize = 8;
// magic, format version, file size
constexpr std::size_t kFixedHeader = kMagicSize + 4 + 8;
constexpr std::size_t kChecksumSize = 4;

constexpr const char* kConfig = "config";
constexpr const char* kFeatures = "frame features";
constexpr const char* kPoints = "map points";
constexpr const char* kKeyframes = "keyframes";

struct Part {
  const char* name;
  SystemPart part;
};
// The System's parts, in file order after the tables.
constexpr Part kParts[] = {
    {"map", SystemPart::kMap},
    {"tracker", SystemPart::kTracker},
    {"local mapper", SystemPart::kLocalMapper},
    {"object map", SystemPart::kObjectMap},
    {"object tracker", SystemPart::kObjectTracker},
    {"sort", SystemPart::kSort},
    {"static objects", SystemPart::kStaticObjects},
    {"system", SystemPart::kRecords},
};

// Every section's name, in file order.
std::vector<const char*> section_names() {
  std::vector<const char*> names = {kConfig, kFeatures, kPoints, kKeyframes};
  for (const Part& p : kParts) names.push_back(p.name);
  return names;
}

// Messages quote bytes of the file (a setting's name): a corrupt one must not make the message
// invalid UTF-8, which Python would turn into a UnicodeDecodeError instead of the ValueError.
std::string printable(const std::string& message) {
  std::string out;
  out.reserve(message.size());
  for (const char c : message) {
    const auto b = static_cast<unsigned char>(c);
    if (b >= 0x20 && b < 0x7f) {
      out += c;
    } else {
      static const char* const kHex = "0123456789abcdef";
      out += "\\x";
      out += kHex[b >> 4];
      out += kHex[b & 0xf];
    }
  }
  return out;
}

[[noreturn]] void fail_named(const std::string& name, const std::string& message) {
  throw ArchiveError(name + ": " + printable(message));
}

void write_section(ArchiveWriter& file, const char* name, const ArchiveWriter& content) {
  const std::vector<std::uint8_t>& bytes = content.data();
  file.string(name);
  file.size(bytes.size());
  file.u32(crc32(bytes.data(), bytes.size()));
  file.append(content);
}

// Reads section `name` with `read`: in version 3 within its length (all of it must be read),
// in version 2 where the previous one ended. Errors name the section.
template <typename Read>
void read_section(ArchiveReader& r, std::uint32_t format, const char* name, Read&& read) {
  try {
    if (format == 2) {
      read(r);
      return;
    }
    const std::string found = r.string("section name");
    if (found != name) r.fail("section name", "found \"" + found + "\"");
    const std::uint64_t length = r.u64("section length");
    r.u32("section checksum");  // the file's checksum covers it (see corrupt_section)
    if (length > r.remaining()) {
      r.fail("section length", std::to_string(length) + " bytes, more than the " +
                                   std::to_string(r.remaining()) + " left");
    }
    ArchiveReader content = r.sub(static_cast<std::size_t>(length), name);
    read(content);
    if (content.remaining() != 0) {
      content.fail("end of section", std::to_string(content.remaining()) + " unread bytes");
    }
  } catch (const ArchiveError& e) {
    throw ArchiveError(std::string("section \"") + name + "\": " + e.what());
  }
}

// The section of a version-3 file whose content fails its own CRC-32, or whose frame is
// damaged; none when the framing cannot be followed or every section checks out (the damage
// is then in the header or the file's checksum).
std::optional<std::string> corrupt_section(const std::uint8_t* data, std::size_t body) {
  try {
    ArchiveReader r(data, body);
    std::uint8_t skip[kFixedHeader];
    r.bytes(skip, kFixedHeader, "header");
    r.string("library version");
    for (const char* name : section_names()) {
      if (r.string("section name") != name) return name;
      const std::uint64_t length = r.u64("section length");
      const std::uint32_t stored = r.u32("section checksum");
      if (length > r.remaining()) return name;
      const std::size_t at = r.position();
      r.sub(static_cast<std::size_t>(length), name);
      if (crc32(data + at, static_cast<std::size_t>(length)) != stored) return name;
    }
  } catch (const ArchiveError&) {
  }
  return std::nullopt;
}

}  // namespace

std::vector<std::uint8_t> SystemArchive::serialize(const System& system) {
  const std::unique_lock<std::mutex> hold = system.hold_steps();
  ArchiveWriter w;
  w.bytes(kMagic, kMagicSize);
  w.u32(kFormatVersion);
  const std::size_t size_at = w.position();
  w.u64(0);  // the file size, patched below
  w.string(version());
  ArchiveWriter config;
  write_config(config, system.config());
  write_section(w, kConfig, config);
  ArchiveSaveRefs refs;
  std::vector<ArchiveWriter> parts(std::size(kParts));
  for (std::size_t k = 0; k < parts.size(); ++k) system.save(kParts[k].part, parts[k], refs);
  // The tables hold what the parts and the keyframes refer to, so they are written after
  // them, but stored first: a reader resolves the parts' references against them.
  ArchiveWriter keyframes, points, features;
  refs.save_keyframes(keyframes);
  refs.save_points(points);
  refs.save_features(features);
  write_section(w, kFeatures, features);
  write_section(w, kPoints, points);
  write_section(w, kKeyframes, keyframes);
  for (std::size_t k = 0; k < parts.size(); ++k) write_section(w, kParts[k].name, parts[k]);
  w.patch_u64(size_at, static_cast<std::uint64_t>(w.position() + kChecksumSize));
  w.u32(crc32(w.data().data(), w.data().size()));
  return std::move(w.data());
}

std::unique_ptr<System> SystemArchive::deserialize(const std::uint8_t* data, std::size_t size,
                                                   const std::string& name) {
  const std::size_t head = std::min(size, kMagicSize);
  if (head == 0 || std::memcmp(data, kMagic, head) != 0) {
    fail_named(name, "not a motslam map file (its first bytes are not the magic \"MOTSLAM\")");
  }
  if (size < kFixedHeader) {
    fail_named(name, "truncated: " + std::to_string(size) + " bytes, shorter than the header");
  }
  ArchiveReader header(data, size);
  std::uint8_t magic[kMagicSize];
  header.bytes(magic, kMagicSize, "magic");
  const std::uint32_t format = header.u32("format version");
  if (format > kFormatVersion) {
    fail_named(name, "format version " + std::to_string(format) + ", this build reads " +
                         std::to_string(kFormatVersion));
  }
  if (format < kOldestFormatVersion) {
    fail_named(name, "format version " + std::to_string(format) +
                         " is no longer read (this build reads versions " +
                         std::to_string(kOldestFormatVersion) + " to " +
                         std::to_string(kFormatVersion) + ")");
  }
  const std::uint64_t declared = header.u64("file size");
  if (size < declared) {
    fail_named(name, "truncated: " + std::to_string(size) + " of " + std::to_string(declared) +
                         " bytes");
  }
  if (size > declared) {
    fail_named(name, "corrupt: " + std::to_string(size) + " bytes, the header says " +
                         std::to_string(declared));
  }
  if (size < kFixedHeader + kChecksumSize) fail_named(name, "corrupt: no room for the checksum");
  const std::size_t body = size - kChecksumSize;
  ArchiveReader tail(data + body, kChecksumSize, body);
  const std::uint32_t stored = tail.u32("checksum");
  const std::uint32_t actual = crc32(data, body);
  if (stored != actual) {
    const std::optional<std::string> section =
        format >= 3 ? corrupt_section(data, body) : std::nullopt;
    if (section) fail_named(name, "corrupt: checksum mismatch in section \"" + *section + "\"");
    fail_named(name, "corrupt: checksum mismatch (CRC-32 of the content " +
                         std::to_string(actual) + ", stored " + std::to_string(stored) + ")");
  }
  try {
    ArchiveReader r(data, body);
    r.bytes(magic, kMagicSize, "magic");
    r.u32("format version");
    r.u64("file size");
    r.string("library version");
    std::optional<Config> config;
    read_section(r, format, kConfig, [&](ArchiveReader& s) { config = read_config(s); });
    std::unique_ptr<System> sys;
    try {
      sys = std::make_unique<System>(*config);
    } catch (const std::invalid_argument& e) {
      r.fail("config", e.what());
    }
    ArchiveLoadRefs refs(config->camera, config->orb);
    read_section(r, format, kFeatures, [&](ArchiveReader& s) { refs.load_features(s); });
    read_section(r, format, kPoints, [&](ArchiveReader& s) { refs.load_points(s); });
    read_section(r, format, kKeyframes, [&](ArchiveReader& s) { refs.load_keyframes(s); });
    for (const Part& p : kParts) {
      read_section(r, format, p.name, [&](ArchiveReader& s) { sys->load(p.part, s, refs); });
    }
    if (r.remaining() != 0) {
      r.fail("end of state", std::to_string(r.remaining()) + " unread bytes");
    }
    return sys;
  } catch (const ArchiveError& e) {
    fail_named(name, e.what());
  }
}

// --- files ---

namespace {

// Makes a rename into the directory of `path` durable. Best effort: some file systems refuse
// fsync on a directory, and the file itself is already on disk.
void sync_directory_of(const std::string& path) {
  const std::size_t slash = path.find_last_of('/');
  // "name" lies in ".", "/name" in "/".
  const std::string dir = slash == std::string::npos
                              ? std::string(".")
                              : path.substr(0, std::max<std::size_t>(slash, 1));
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY);
  if (fd < 0) return;
  (void)::fsync(fd);
  ::close(fd);
}

}  // namespace

void SystemArchive::save(const System& system, const std::string& path) {
  const std::vector<std::uint8_t> bytes = serialize(system);
  // A name of its own per save, so that concurrent saves to one path do not share it.
  static std::atomic<unsigned long> saves{0};
  const std::string tmp =
      path + ".tmp-" + std::to_string(::getpid()) + "-" + std::to_string(saves++);
  errno = 0;
  std::FILE* f = std::fopen(tmp.c_str(), "wb");
  if (!f) {
    const int e = errno;
    throw ArchiveIoError(path + ": cannot write (" + std::strerror(e) + ")", e, path);
  }
  const std::size_t written = std::fwrite(bytes.data(), 1, bytes.size(), f);
  int e = written == bytes.size() ? 0 : (errno ? errno : EIO);
  if (std::fflush(f) != 0 && e == 0) e = errno ? errno : EIO;
  // On disk before the rename: otherwise a power loss can leave `path` naming an empty file.
  if (e == 0 && ::fsync(::fileno(f)) != 0) e = errno ? errno : EIO;
  if (std::fclose(f) != 0 && e == 0) e = errno ? errno : EIO;
  if (e == 0 && std::rename(tmp.c_str(), path.c_str()) != 0) e = errno ? errno : EIO;
  if (e != 0) {
    std::remove(tmp.c_str());
    throw ArchiveIoError(path + ": cannot write (" + std::strerror(e) + ")", e, path);
  }
  sync_directory_of(path);
}

std::unique_ptr<System> SystemArchive::load(const std::string& path) {
  errno = 0;
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) {
    const int e = errno;
    throw ArchiveIoError(path + ": cannot read (" + std::strerror(e) + ")", e, path);
  }
  std::vector<std::uint8_t> bytes;
  std::uint8_t chunk[1 << 16];
  int e = 0;
  while (true) {
    const std::size_t n = std::fread(chunk, 1, sizeof chunk, f);
    bytes.insert(bytes.end(), chunk, chunk + n);
    if (n < sizeof chunk) {
      if (std::ferror(f)) e = errno ? errno : EIO;
      break;
    }
  }
  std::fclose(f);
  if (e != 0) throw ArchiveIoError(path + ": cannot read (" + std::strerror(e) + ")", e, path);
  return deserialize(bytes.data(), bytes.size(), path);
}

}  // namespace motslam
