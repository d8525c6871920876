#include "motslam/io/archive.h"

#include <array>
#include <cmath>
#include <cstring>

namespace motslam {

namespace {

// Slicing by 8 (eight tables, one per byte position of a 64-bit step): the same CRC as the
// byte-wise loop, several times faster, which matters as a save computes it twice per byte
// (its section's and the file's).
using CrcTables = std::array<std::array<std::uint32_t, 256>, 8>;

CrcTables make_crc_tables() {
  CrcTables t{};
  for (std::uint32_t n = 0; n < 256; ++n) {
    std::uint32_t c = n;
    for (int k = 0; k < 8; ++k) c = (c & 1U) ? 0xEDB88320U ^ (c >> 1) : c >> 1;
    t[0][n] = c;
  }
  for (std::size_t k = 1; k < 8; ++k) {
    for (std::uint32_t n = 0; n < 256; ++n) {
      t[k][n] = (t[k - 1][n] >> 8) ^ t[0][t[k - 1][n] & 0xFFU];
    }
  }
  return t;
}

std::uint32_t load_le32(const std::uint8_t* p) {
  return static_cast<std::uint32_t>(p[0]) | static_cast<std::uint32_t>(p[1]) << 8 |
         static_cast<std::uint32_t>(p[2]) << 16 | static_cast<std::uint32_t>(p[3]) << 24;
}

}  // namespace

std::uint32_t crc32(const std::uint8_t* data, std::size_t n, std::uint32_t crc) {
  static const CrcTables t = make_crc_tables();
  std::uint32_t c = crc ^ 0xFFFFFFFFU;
  for (; n >= 8; n -= 8, data += 8) {
    const std::uint32_t lo = c ^ load_le32(data), hi = load_le32(data + 4);
    c = t[7][lo & 0xFFU] ^ t[6][(lo >> 8) & 0xFFU] ^ t[5][(lo >> 16) & 0xFFU] ^ t[4][lo >> 24] ^
        t[3][hi & 0xFFU] ^ t[2][(hi >> 8) & 0xFFU] ^ t[1][(hi >> 16) & 0xFFU] ^ t[0][hi >> 24];
  }
  for (; n > 0; --n, ++data) c = t[0][(c ^ *data) & 0xFFU] ^ (c >> 8);
  return c ^ 0xFFFFFFFFU;
}

// --- writer ---

template <typename T>
void ArchiveWriter::scalar(T v) {
  for (std::size_t k = 0; k < sizeof(T); ++k) {
    buf_.push_back(static_cast<std::uint8_t>((v >> (8 * k)) & 0xFFU));
  }
}

void ArchiveWriter::u32(std::uint32_t v) { scalar(v); }
void ArchiveWriter::u64(std::uint64_t v) { scalar(v); }

void ArchiveWriter::f32(float v) {
  std::uint32_t bits = 0;
  std::memcpy(&bits, &v, sizeof bits);
  u32(bits);
}

void ArchiveWriter::f64(double v) {
  std::uint64_t bits = 0;
  std::memcpy(&bits, &v, sizeof bits);
  u64(bits);
}

void ArchiveWriter::bytes(const void* data, std::size_t n) {
  const auto* p = static_cast<const std::uint8_t*>(data);
  buf_.insert(buf_.end(), p, p + n);
}

void ArchiveWriter::string(const std::string& s) {
  size(s.size());
  bytes(s.data(), s.size());
}

void ArchiveWriter::mat(const cv::Mat& m) {
  if (m.dims > 2) throw std::invalid_argument("ArchiveWriter::mat: 2-D matrices only");
  i32(m.type());
  i32(m.rows);
  i32(m.cols);
  const std::size_t row_bytes = static_cast<std::size_t>(m.cols) * m.elemSize();
  for (int r = 0; r < m.rows; ++r) bytes(m.ptr(r), row_bytes);
}

void ArchiveWriter::se3(const SE3& T) {
  const Eigen::Quaterniond& q = T.so3().quaternion();
  f64(q.x());
  f64(q.y());
  f64(q.z());
  f64(q.w());
  const Eigen::Vector3d& t = T.translation();
  f64(t.x());
  f64(t.y());
  f64(t.z());
}

void ArchiveWriter::vector3(const Eigen::Vector3d& v) {
  f64(v.x());
  f64(v.y());
  f64(v.z());
}

void ArchiveWriter::bools(const std::vector<bool>& v) {
  size(v.size());
  for (const bool b : v) boolean(b);
}

void ArchiveWriter::int_set(const std::set<int>& s) {
  size(s.size());
  for (const int v : s) i32(v);
}

void ArchiveWriter::long_int_map(const std::map<long, int>& m) {
  size(m.size());
  for (const auto& [k, v] : m) {
    i64(k);
    i32(v);
  }
}

void ArchiveWriter::patch_u64(std::size_t offset, std::uint64_t v) {
  if (offset + 8 > buf_.size()) throw std::out_of_range("ArchiveWriter::patch_u64: past the end");
  for (std::size_t k = 0; k < 8; ++k) {
    buf_[offset + k] = static_cast<std::uint8_t>((v >> (8 * k)) & 0xFFU);
  }
}

// --- reader ---

void ArchiveReader::fail(const char* what, const std::string& message) const {
  throw ArchiveError(std::string(what) + ": " + message + " (byte " +
                     std::to_string(offset_ + pos_) + ")");
}

void ArchiveReader::need(std::size_t n, const char* what) const {
  if (n > size_ - pos_) {
    throw ArchiveError("truncated at byte " + std::to_string(offset_ + size_) + " while reading " +
                       what + " (" + std::to_string(n) + " bytes needed at byte " +
                       std::to_string(offset_ + pos_) + ")");
  }
}

template <typename T>
T ArchiveReader::scalar(const char* what) {
  need(sizeof(T), what);
  T v = 0;
  for (std::size_t k = 0; k < sizeof(T); ++k) v |= static_cast<T>(data_[pos_ + k]) << (8 * k);
  pos_ += sizeof(T);
  return v;
}

std::uint8_t ArchiveReader::u8(const char* what) { return scalar<std::uint8_t>(what); }
std::uint32_t ArchiveReader::u32(const char* what) { return scalar<std::uint32_t>(what); }
std::uint64_t ArchiveReader::u64(const char* what) { return scalar<std::uint64_t>(what); }

bool ArchiveReader::boolean(const char* what) {
  const std::uint8_t b = u8(what);
  if (b > 1) {
    --pos_;
    fail(what, "expected a boolean 0 or 1, got " + std::to_string(b));
  }
  return b == 1;
}

float ArchiveReader::f32(const char* what) {
  const std::uint32_t bits = u32(what);
  float v = 0.0f;
  std::memcpy(&v, &bits, sizeof v);
  return v;
}

double ArchiveReader::f64(const char* what) {
  const std::uint64_t bits = u64(what);
  double v = 0.0;
  std::memcpy(&v, &bits, sizeof v);
  return v;
}

std::size_t ArchiveReader::count(const char* what, std::size_t min_bytes_each) {
  const std::uint64_t n = u64(what);
  const std::size_t each = min_bytes_each == 0 ? 1 : min_bytes_each;
  if (n > remaining() / each) {
    fail(what, "truncated: " + std::to_string(n) + " items of at least " + std::to_string(each) +
                   " bytes do not fit in the remaining " + std::to_string(remaining()) +
                   " bytes");
  }
  return static_cast<std::size_t>(n);
}

void ArchiveReader::bytes(void* out, std::size_t n, const char* what) {
  need(n, what);
  if (n > 0) std::memcpy(out, data_ + pos_, n);
  pos_ += n;
}

std::string ArchiveReader::string(const char* what) {
  const std::size_t n = count(what, 1);
  std::string s(n, '\0');
  bytes(s.data(), n, what);
  return s;
}

cv::Mat ArchiveReader::mat(const char* what) {
  const std::int32_t type = i32(what), rows = i32(what), cols = i32(what);
  if (rows < 0 || cols < 0 || type < 0 || type > CV_MAKETYPE(CV_DEPTH_MAX - 1, CV_CN_MAX)) {
    fail(what, "bad matrix header (type " + std::to_string(type) + ", " + std::to_string(rows) +
                   "x" + std::to_string(cols) + ")");
  }
  const std::size_t elem = CV_ELEM_SIZE(type);
  const std::size_t row_bytes = static_cast<std::size_t>(cols) * elem;
  if (row_bytes != 0 && static_cast<std::size_t>(rows) > remaining() / row_bytes) {
    throw ArchiveError("truncated at byte " + std::to_string(offset_ + size_) + " while reading " +
                       what + " (a " + std::to_string(rows) + "x" + std::to_string(cols) +
                       " matrix at byte " + std::to_string(offset_ + pos_) + ")");
  }
  cv::Mat m(rows, cols, type);
  for (int r = 0; r < rows; ++r) bytes(m.ptr(r), row_bytes, what);
  return m;
}

SE3 ArchiveReader::se3(const char* what) {
  Eigen::Quaterniond q;
  q.x() = f64(what);
  q.y() = f64(what);
  q.z() = f64(what);
  q.w() = f64(what);
  Eigen::Vector3d t;
  t.x() = f64(what);
  t.y() = f64(what);
  t.z() = f64(what);
  if (!q.coeffs().allFinite() || !t.allFinite() || std::abs(q.norm() - 1.0) > 1e-6) {
    fail(what, "not a finite rigid transform (unit quaternion and translation)");
  }
  // The quaternion as stored (SO3's public constructor would normalise it again).
  return SE3(SO3(q, 0), t);
}

Eigen::Vector3d ArchiveReader::vector3(const char* what) {
  Eigen::Vector3d v;
  v.x() = f64(what);
  v.y() = f64(what);
  v.z() = f64(what);
  return v;
}

std::vector<bool> ArchiveReader::bools(const char* what) {
  const std::size_t n = count(what, 1);
  std::vector<bool> v(n);
  for (std::size_t k = 0; k < n; ++k) v[k] = boolean(what);
  return v;
}

std::set<int> ArchiveReader::int_set(const char* what) {
  const std::size_t n = count(what, 4);
  std::set<int> s;
  for (std::size_t k = 0; k < n; ++k) s.insert(i32(what));
  if (s.size() != n) fail(what, "repeated entry");
  return s;
}

std::map<long, int> ArchiveReader::long_int_map(const char* what) {
  const std::size_t n = count(what, 12);
  std::map<long, int> m;
  for (std::size_t k = 0; k < n; ++k) {
    const long key = i64(what);
    m[key] = i32(what);
  }
  if (m.size() != n) fail(what, "repeated key");
  return m;
}

ArchiveReader ArchiveReader::sub(std::size_t n, const char* what) {
  need(n, what);
  ArchiveReader r(data_ + pos_, n, offset_ + pos_);
  pos_ += n;
  return r;
}

}  // namespace motslam
