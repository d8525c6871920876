#pragma once

// A small binary archive for System::save / load (system_archive.h): a little-endian writer and
// a bounds-checked reader of fixed-size scalars, strings, Eigen matrices, cv::Mat, SE3 and the
// few containers the state is made of, and the standard CRC-32 (the zlib / PNG polynomial
// 0xEDB88320) that guards a file. Each serialised class writes its own members with these
// (its save / load); this header is the bottom of io/ and every folder above geometry/ may
// include it.
//
// Every value is written in a fixed width regardless of the platform: integers as int32 /
// int64 / uint*, reals as the IEEE-754 bits of a float or double, little-endian. An SE3 is its
// unit quaternion (x, y, z, w) and translation as stored, so a reloaded pose is bit-identical
// (SO3's normalising constructor is bypassed). A read past the end throws ArchiveError
// "truncated at byte N while reading X"; a count that could not fit in the rest of the data
// is refused before anything is allocated.

#include <cstddef>
#include <cstdint>
#include <map>
#include <set>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "motslam/geometry/se3.h"

namespace motslam {

/// Malformed archive content (truncated, corrupt, inconsistent). A std::invalid_argument, so
/// that the Python bindings raise ValueError.
class ArchiveError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

/// The standard CRC-32 of `n` bytes, continuing from `crc` (0 to start):
/// crc32("123456789") == 0xCBF43926.
std::uint32_t crc32(const std::uint8_t* data, std::size_t n, std::uint32_t crc = 0);

class ArchiveWriter {
 public:
  void u8(std::uint8_t v) { buf_.push_back(v); }
  void u32(std::uint32_t v);
  void u64(std::uint64_t v);
  void i32(std::int32_t v) { u32(static_cast<std::uint32_t>(v)); }
  void i64(std::int64_t v) { u64(static_cast<std::uint64_t>(v)); }
  void boolean(bool v) { u8(v ? 1 : 0); }
  void f32(float v);
  void f64(double v);
  /// A count or size (uint64).
  void size(std::size_t n) { u64(static_cast<std::uint64_t>(n)); }
  void bytes(const void* data, std::size_t n);
  /// Length (uint64) and bytes.
  void string(const std::string& s);
  /// Rows, cols (uint64), then the entries in row-major order (double, float and int scalars).
  template <typename Derived>
  void matrix(const Eigen::MatrixBase<Derived>& m);
  /// Type (int32), rows, cols (int32), then the rows' bytes; 2-D matrices only.
  void mat(const cv::Mat& m);
  /// The quaternion x, y, z, w and the translation, as stored.
  void se3(const SE3& T);
  /// x, y, z (no shape: the length is fixed).
  void vector3(const Eigen::Vector3d& v);
  /// Count, then one byte (0 or 1) each.
  void bools(const std::vector<bool>& v);
  /// Count, then the values (int32) in increasing order.
  void int_set(const std::set<int>& s);
  /// Count, then each key (int64) and its value (int32), in key order.
  void long_int_map(const std::map<long, int>& m);
  /// Appends another writer's bytes.
  void append(const ArchiveWriter& other) { bytes(other.buf_.data(), other.buf_.size()); }

  /// Overwrites 8 bytes at `offset` (already written) with v.
  void patch_u64(std::size_t offset, std::uint64_t v);
  std::size_t position() const { return buf_.size(); }
  const std::vector<std::uint8_t>& data() const { return buf_; }
  std::vector<std::uint8_t>& data() { return buf_; }

 private:
  template <typename T>
  void scalar(T v);
  std::vector<std::uint8_t> buf_;
};

class ArchiveReader {
 public:
  /// Reads `data[0, size)`; the data must outlive the reader. Messages count bytes from
  /// `offset` (where `data` lies in its file), so that a section's reader names file offsets.
  ArchiveReader(const std::uint8_t* data, std::size_t size, std::size_t offset = 0)
      : data_(data), size_(size), offset_(offset) {}

  std::uint8_t u8(const char* what);
  std::uint32_t u32(const char* what);
  std::uint64_t u64(const char* what);
  std::int32_t i32(const char* what) { return static_cast<std::int32_t>(u32(what)); }
  std::int64_t i64(const char* what) { return static_cast<std::int64_t>(u64(what)); }
  /// 0 or 1; any other byte is an error.
  bool boolean(const char* what);
  float f32(const char* what);
  double f64(const char* what);
  /// A count of items of at least `min_bytes_each` bytes each (>= 1): refused when they could
  /// not fit in the rest of the data.
  std::size_t count(const char* what, std::size_t min_bytes_each);
  void bytes(void* out, std::size_t n, const char* what);
  std::string string(const char* what);
  /// A matrix written by ArchiveWriter::matrix into M (fixed dimensions must agree).
  template <typename M>
  M matrix(const char* what);
  cv::Mat mat(const char* what);
  SE3 se3(const char* what);
  Eigen::Vector3d vector3(const char* what);
  std::vector<bool> bools(const char* what);
  /// Refuses a repeated value.
  std::set<int> int_set(const char* what);
  /// Refuses a repeated key.
  std::map<long, int> long_int_map(const char* what);
  /// A reader of the next n bytes (which this one skips), naming the same file offsets.
  ArchiveReader sub(std::size_t n, const char* what);

  /// Bytes read so far, from the start of `data`.
  std::size_t position() const { return pos_; }
  std::size_t remaining() const { return size_ - pos_; }
  /// Throws ArchiveError "what: <message> (byte N)", N counted from the file's start.
  [[noreturn]] void fail(const char* what, const std::string& message) const;

 private:
  void need(std::size_t n, const char* what) const;
  template <typename T>
  T scalar(const char* what);
  const std::uint8_t* data_;
  std::size_t size_;
  std::size_t offset_;
  std::size_t pos_ = 0;
};

// --- templates ---

template <typename Derived>
void ArchiveWriter::matrix(const Eigen::MatrixBase<Derived>& m) {
  using Scalar = typename Derived::Scalar;
  static_assert(std::is_same_v<Scalar, double> || std::is_same_v<Scalar, float> ||
                    std::is_same_v<Scalar, int>,
                "ArchiveWriter::matrix: double, float or int entries");
  size(static_cast<std::size_t>(m.rows()));
  size(static_cast<std::size_t>(m.cols()));
  for (Eigen::Index i = 0; i < m.rows(); ++i) {
    for (Eigen::Index j = 0; j < m.cols(); ++j) {
      if constexpr (std::is_same_v<Scalar, double>) {
        f64(m(i, j));
      } else if constexpr (std::is_same_v<Scalar, float>) {
        f32(m(i, j));
      } else {
        i32(m(i, j));
      }
    }
  }
}

template <typename M>
M ArchiveReader::matrix(const char* what) {
  using Scalar = typename M::Scalar;
  const std::uint64_t rows = u64(what), cols = u64(what);
  if ((M::RowsAtCompileTime != Eigen::Dynamic &&
       rows != static_cast<std::uint64_t>(M::RowsAtCompileTime)) ||
      (M::ColsAtCompileTime != Eigen::Dynamic &&
       cols != static_cast<std::uint64_t>(M::ColsAtCompileTime))) {
    fail(what, "unexpected matrix shape " + std::to_string(rows) + "x" + std::to_string(cols));
  }
  constexpr std::size_t entry = sizeof(Scalar) == 8 ? 8 : 4;
  if (cols != 0 && rows > remaining() / entry / cols) {
    fail(what, "truncated: a " + std::to_string(rows) + "x" + std::to_string(cols) +
                   " matrix does not fit in the remaining " + std::to_string(remaining()) +
                   " bytes");
  }
  M m;
  m.resize(static_cast<Eigen::Index>(rows), static_cast<Eigen::Index>(cols));
  for (Eigen::Index i = 0; i < m.rows(); ++i) {
    for (Eigen::Index j = 0; j < m.cols(); ++j) {
      if constexpr (std::is_same_v<Scalar, double>) {
        m(i, j) = f64(what);
      } else if constexpr (std::is_same_v<Scalar, float>) {
        m(i, j) = f32(what);
      } else {
        m(i, j) = i32(what);
      }
    }
  }
  return m;
}

}  // namespace motslam
