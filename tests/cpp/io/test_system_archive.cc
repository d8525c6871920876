// System save / load (system_archive.h) and its binary archive (archive.h): exact round trips
// of every encoded type, the CRC-32 check value, truncation at every byte and single flipped
// bytes detected (and traced to their section), and a System that continues after a reload
// with bit-identical poses.

#include <gtest/gtest.h>

#include <cstdint>
#include <cstring>
#include <limits>
#include <memory>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "motslam/io/archive.h"
#include "motslam/map/archive_refs.h"
#include "motslam/system.h"
#include "motslam/io/system_archive.h"
#include "test_sliding_plane.h"

namespace motslam {
namespace {

TEST(Archive, Crc32CheckValue) {
  const std::string s = "123456789";
  EXPECT_EQ(crc32(reinterpret_cast<const std::uint8_t*>(s.data()), s.size()), 0xCBF43926U);
  EXPECT_EQ(crc32(nullptr, 0), 0U);
  // Continuation: the CRC of a concatenation from the CRC of its first part.
  const auto* p = reinterpret_cast<const std::uint8_t*>(s.data());
  EXPECT_EQ(crc32(p + 4, 5, crc32(p, 4)), 0xCBF43926U);
}

// The CRC-32 bit by bit, as its definition reads: the table-driven one must agree.
std::uint32_t crc32_bitwise(const std::uint8_t* data, std::size_t n) {
  std::uint32_t c = 0xFFFFFFFFU;
  for (std::size_t i = 0; i < n; ++i) {
    c ^= data[i];
    for (int k = 0; k < 8; ++k) c = (c & 1U) ? 0xEDB88320U ^ (c >> 1) : c >> 1;
  }
  return c ^ 0xFFFFFFFFU;
}

TEST(Archive, Crc32AgreesWithTheBitwiseDefinition) {
  std::mt19937 rng(5);
  std::vector<std::uint8_t> data(300);
  for (auto& b : data) b = static_cast<std::uint8_t>(rng());
  // Every length around the 8-byte steps, and every split of a continuation.
  for (std::size_t n = 0; n <= data.size(); ++n) {
    ASSERT_EQ(crc32(data.data(), n), crc32_bitwise(data.data(), n)) << n << " bytes";
  }
  for (std::size_t k = 0; k <= 40; ++k) {
    EXPECT_EQ(crc32(data.data() + k, 40 - k, crc32(data.data(), k)),
              crc32_bitwise(data.data(), 40));
  }
}

// A small archive of every encoded type, and a reader check of it.
std::vector<std::uint8_t> small_archive() {
  ArchiveWriter w;
  w.u8(200);
  w.u32(0xDEADBEEFU);
  w.u64(0x0123456789ABCDEFULL);
  w.i32(-7);
  w.i64(-1234567890123LL);
  w.boolean(true);
  w.f32(-0.0f);
  w.f64(std::numeric_limits<double>::quiet_NaN());
  w.f64(1.0 / 3.0);
  w.string("motslam");
  Eigen::Matrix<double, 2, 3> m;
  m << 1, 2, 3, 4, 5, 6.5;
  w.matrix(m);
  Eigen::VectorXi v(3);
  v << -1, 0, 7;
  w.matrix(v);
  cv::Mat mat(2, 3, CV_32SC1);
  for (int i = 0; i < 6; ++i) mat.at<std::int32_t>(i / 3, i % 3) = i * 1000 - 2;
  w.mat(mat);
  w.mat(cv::Mat());
  const SE3 T = SE3::exp((SE3::Tangent() << 0.1, -2.0, 3.0, 0.3, 0.2, -0.1).finished());
  w.se3(T * T.inverse() * T);  // a quaternion whose norm is not exactly 1
  return w.data();
}

TEST(Archive, RoundTripsEveryTypeExactly) {
  const std::vector<std::uint8_t> data = small_archive();
  ArchiveReader r(data.data(), data.size());
  EXPECT_EQ(r.u8("a"), 200);
  EXPECT_EQ(r.u32("a"), 0xDEADBEEFU);
  EXPECT_EQ(r.u64("a"), 0x0123456789ABCDEFULL);
  EXPECT_EQ(r.i32("a"), -7);
  EXPECT_EQ(r.i64("a"), -1234567890123LL);
  EXPECT_TRUE(r.boolean("a"));
  const float z = r.f32("a");
  EXPECT_TRUE(z == 0.0f && std::signbit(z));
  EXPECT_TRUE(std::isnan(r.f64("a")));
  EXPECT_EQ(r.f64("a"), 1.0 / 3.0);
  EXPECT_EQ(r.string("a"), "motslam");
  const auto m = r.matrix<Eigen::Matrix<double, 2, 3>>("a");
  EXPECT_EQ(m(1, 2), 6.5);
  EXPECT_EQ(m(0, 1), 2.0);
  const auto v = r.matrix<Eigen::VectorXi>("a");
  ASSERT_EQ(v.size(), 3);
  EXPECT_EQ(v(0), -1);
  EXPECT_EQ(v(2), 7);
  const cv::Mat mat = r.mat("a");
  ASSERT_EQ(mat.type(), CV_32SC1);
  ASSERT_EQ(mat.rows, 2);
  EXPECT_EQ(mat.at<std::int32_t>(1, 2), 4998);
  EXPECT_TRUE(r.mat("a").empty());
  const SE3 T = SE3::exp((SE3::Tangent() << 0.1, -2.0, 3.0, 0.3, 0.2, -0.1).finished());
  const SE3 expected = T * T.inverse() * T;
  const SE3 got = r.se3("a");
  // Bit-identical: the quaternion is not normalised again.
  EXPECT_EQ(std::memcmp(got.so3().quaternion().coeffs().data(),
                        expected.so3().quaternion().coeffs().data(), 4 * sizeof(double)),
            0);
  EXPECT_EQ(std::memcmp(got.translation().data(), expected.translation().data(),
                        3 * sizeof(double)),
            0);
  EXPECT_EQ(r.remaining(), 0U);
  // Little-endian on every platform.
  EXPECT_EQ(data[1], 0xEF);
  EXPECT_EQ(data[4], 0xDE);
}

// Reads the whole small archive as RoundTripsEveryTypeExactly does.
void read_small_archive(const std::uint8_t* data, std::size_t size) {
  ArchiveReader r(data, size);
  r.u8("u8");
  r.u32("u32");
  r.u64("u64");
  r.i32("i32");
  r.i64("i64");
  r.boolean("bool");
  r.f32("f32");
  r.f64("f64");
  r.f64("f64");
  r.string("string");
  r.matrix<Eigen::Matrix<double, 2, 3>>("matrix");
  r.matrix<Eigen::VectorXi>("vector");
  r.mat("mat");
  r.mat("empty mat");
  r.se3("se3");
}

TEST(Archive, TruncationAtEveryByteThrows) {
  const std::vector<std::uint8_t> data = small_archive();
  ASSERT_NO_THROW(read_small_archive(data.data(), data.size()));
  for (std::size_t n = 0; n < data.size(); ++n) {
    const std::vector<std::uint8_t> cut(data.begin(), data.begin() + n);
    try {
      read_small_archive(cut.data(), cut.size());
      ADD_FAILURE() << "no error when truncated to " << n << " bytes";
    } catch (const ArchiveError& e) {
      EXPECT_NE(std::string(e.what()).find("truncated"), std::string::npos) << e.what();
    }
  }
}

TEST(Archive, RefusesCountsThatCannotFit) {
  ArchiveWriter w;
  w.u64(1ULL << 60);  // a corrupt count
  w.u32(0);
  ArchiveReader r(w.data().data(), w.data().size());
  EXPECT_THROW(r.count("items", 8), ArchiveError);
  ArchiveWriter w2;
  w2.i32(CV_8UC1);
  w2.i32(1 << 30);
  w2.i32(1 << 30);
  ArchiveReader r2(w2.data().data(), w2.data().size());
  EXPECT_THROW(r2.mat("mat"), ArchiveError);
  ArchiveWriter w3;
  w3.u8(2);
  ArchiveReader r3(w3.data().data(), w3.data().size());
  EXPECT_THROW(r3.boolean("flag"), ArchiveError);
}

// --- System ---

Config small_config(Mode mode) { return testing::sliding_config(mode); }

FrameInput frame_input(int k) { return testing::sliding_frame(k); }

// One section of a version-3 file (system_archive.h), where its frame and content begin.
struct Section {
  std::string name;
  std::size_t frame_at = 0, content_at = 0;
  std::vector<std::uint8_t> content;
};

std::vector<Section> sections_of(const std::vector<std::uint8_t>& bytes) {
  ArchiveReader r(bytes.data(), bytes.size() - 4);
  r.sub(20, "magic, version, size");
  r.string("library version");
  std::vector<Section> out;
  while (r.remaining() > 0) {
    Section s;
    s.frame_at = r.position();
    s.name = r.string("section name");
    const std::size_t n = r.u64("section length");
    r.u32("section checksum");
    s.content_at = r.position();
    r.sub(n, "section content");
    s.content.assign(bytes.begin() + static_cast<long>(s.content_at),
                     bytes.begin() + static_cast<long>(s.content_at + n));
    out.push_back(std::move(s));
  }
  return out;
}

const std::vector<std::string> kSectionNames = {
    "config",  "frame features", "map points", "keyframes",      "map",    "tracker",
    "local mapper", "object map", "object tracker", "sort", "static objects", "system"};

bool same_pose(const SE3& a, const SE3& b) {
  return std::memcmp(a.so3().quaternion().coeffs().data(), b.so3().quaternion().coeffs().data(),
                     4 * sizeof(double)) == 0 &&
         std::memcmp(a.translation().data(), b.translation().data(), 3 * sizeof(double)) == 0;
}

TEST(SystemArchive, ContinuesBitIdenticallyAfterReload) {
  const Config config = small_config(Mode::kRgbd);
  System uninterrupted(config), first(config);
  constexpr int kSaveAt = 8, kFrames = 20;
  std::vector<StepResult> expected;
  for (int k = 0; k < kFrames; ++k) expected.push_back(uninterrupted.step(frame_input(k)));
  for (int k = 0; k < kSaveAt; ++k) first.step(frame_input(k));
  ASSERT_NE(expected[kSaveAt - 1].state, TrackingState::kInitializing);

  const std::vector<std::uint8_t> bytes = SystemArchive::serialize(first);
  EXPECT_EQ(SystemArchive::serialize(first), bytes);  // saving twice: the same bytes
  std::unique_ptr<System> loaded = SystemArchive::deserialize(bytes.data(), bytes.size());
  // Saving the loaded system gives the same bytes: every member survived the trip.
  EXPECT_EQ(SystemArchive::serialize(*loaded), bytes);
  EXPECT_EQ(*loaded->last_timestamp(), 0.1 * (kSaveAt - 1));
  int keyframes = 0, tracked = 0;
  for (int k = kSaveAt; k < kFrames; ++k) {
    const StepResult r = loaded->step(frame_input(k));
    const StepResult& e = expected[static_cast<std::size_t>(k)];
    EXPECT_TRUE(same_pose(r.T_wc, e.T_wc)) << "frame " << k;
    EXPECT_EQ(r.state, e.state);
    EXPECT_EQ(r.num_tracked, e.num_tracked);
    EXPECT_EQ(r.is_keyframe, e.is_keyframe);
    keyframes += r.is_keyframe ? 1 : 0;
    tracked += r.state == TrackingState::kOk ? 1 : 0;
  }
  EXPECT_GE(tracked, kFrames - kSaveAt - 2);
  EXPECT_GT(keyframes, 0);
  const std::vector<SE3> a = uninterrupted.trajectory(), b = loaded->trajectory();
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t k = 0; k < a.size(); ++k) EXPECT_TRUE(same_pose(a[k], b[k])) << k;
  EXPECT_EQ(uninterrupted.map_points(), loaded->map_points());
  EXPECT_EQ(uninterrupted.keyframe_ids(), loaded->keyframe_ids());
  // And the final states agree byte for byte, section by section, but for the wall time of
  // the last local BA (LocalMappingStats::ba_seconds, the local mapper's last 8 bytes).
  const std::vector<Section> x = sections_of(SystemArchive::serialize(uninterrupted));
  const std::vector<Section> y = sections_of(SystemArchive::serialize(*loaded));
  ASSERT_EQ(x.size(), kSectionNames.size());
  ASSERT_EQ(y.size(), kSectionNames.size());
  for (std::size_t k = 0; k < x.size(); ++k) {
    EXPECT_EQ(x[k].name, kSectionNames[k]);
    EXPECT_EQ(y[k].name, kSectionNames[k]);
    ASSERT_EQ(x[k].content.size(), y[k].content.size()) << x[k].name;
    const std::size_t exempt = x[k].name == "local mapper" ? 8 : 0;
    ASSERT_GE(x[k].content.size(), exempt);
    EXPECT_TRUE(std::equal(x[k].content.begin(), x[k].content.end() - static_cast<long>(exempt),
                           y[k].content.begin()))
        << x[k].name;
  }
}

TEST(SystemArchive, ConfigRoundTripsByName) {
  Config c = small_config(Mode::kMono);
  c.fps = 12.5;
  c.sort.max_age = 3;
  c.sort.class_aware = false;
  c.object_ba = false;
  c.max_fixed_keyframes_ba = 7;
  ArchiveWriter w;
  write_config(w, c);
  ArchiveReader r(w.data().data(), w.data().size());
  const Config d = read_config(r);
  EXPECT_EQ(d.mode, Mode::kMono);
  EXPECT_EQ(d.fps, 12.5);
  EXPECT_EQ(d.sort.max_age, 3);
  EXPECT_FALSE(d.sort.class_aware);
  EXPECT_FALSE(d.object_ba);
  EXPECT_EQ(d.max_fixed_keyframes_ba, 7);
  EXPECT_EQ(d.camera.width(), testing::kSlidingWidth);
  EXPECT_EQ(d.camera.cx(), 159.5);
  EXPECT_EQ(d.orb.n_features, 600);
  // Writing the read config again gives the same bytes.
  ArchiveWriter w2;
  write_config(w2, d);
  EXPECT_EQ(w2.data(), w.data());
}

std::string error_of(const std::vector<std::uint8_t>& bytes) {
  try {
    SystemArchive::deserialize(bytes.data(), bytes.size(), "map.bin");
  } catch (const ArchiveError& e) {
    return e.what();
  }
  return "";
}

TEST(SystemArchive, NamesWhatIsWrongWithAFile) {
  System sys(small_config(Mode::kRgbd));
  for (int k = 0; k < 3; ++k) sys.step(frame_input(k));
  const std::vector<std::uint8_t> bytes = SystemArchive::serialize(sys);
  EXPECT_EQ(error_of(bytes), "");

  std::vector<std::uint8_t> b = bytes;
  b[0] = 'X';
  EXPECT_NE(error_of(b).find("map.bin: not a motslam map file"), std::string::npos);
  EXPECT_NE(error_of({}).find("not a motslam map file"), std::string::npos);
  b = bytes;
  b[8] = 4;  // format version 4
  EXPECT_NE(error_of(b).find("map.bin: format version 4, this build reads 3"), std::string::npos)
      << error_of(b);
  b[8] = 1;
  EXPECT_NE(error_of(b).find("format version 1 is no longer read"), std::string::npos)
      << error_of(b);
  b.assign(bytes.begin(), bytes.begin() + static_cast<long>(bytes.size() / 2));
  EXPECT_NE(error_of(b).find("truncated"), std::string::npos) << error_of(b);
  // A flipped byte is traced to its section, in its content or its frame.
  const std::vector<Section> sections = sections_of(bytes);
  ASSERT_EQ(sections.size(), kSectionNames.size());
  for (const Section& s : sections) {
    if (s.content.empty()) continue;
    for (const std::size_t at : {s.content_at, s.content_at + s.content.size() - 1, s.frame_at}) {
      b = bytes;
      b[at] ^= 0x10;
      EXPECT_NE(error_of(b).find("map.bin: corrupt: checksum mismatch in section \"" + s.name +
                                 "\""),
                std::string::npos)
          << error_of(b);
    }
  }
  b = bytes;
  // The file size, declared one byte short (one byte long reads as a truncated file).
  std::uint64_t declared = 0;
  std::memcpy(&declared, b.data() + 12, sizeof declared);
  --declared;
  std::memcpy(b.data() + 12, &declared, sizeof declared);
  EXPECT_NE(error_of(b).find("map.bin: corrupt"), std::string::npos) << error_of(b);
  b = bytes;
  b[bytes.size() - 1] ^= 0x01;  // the file's checksum: every section checks out
  EXPECT_NE(error_of(b).find("map.bin: corrupt: checksum mismatch (CRC-32"), std::string::npos)
      << error_of(b);
}

// `bytes` with its file checksum made right again, as a buggy writer would leave it.
std::vector<std::uint8_t> resealed(std::vector<std::uint8_t> bytes) {
  const std::size_t body = bytes.size() - 4;
  const std::uint32_t c = crc32(bytes.data(), body);
  for (std::size_t k = 0; k < 4; ++k) bytes[body + k] = static_cast<std::uint8_t>(c >> (8 * k));
  return bytes;
}

TEST(SystemArchive, InconsistentContentNamesItsSection) {
  System sys(small_config(Mode::kRgbd));
  for (int k = 0; k < 3; ++k) sys.step(frame_input(k));
  const std::vector<std::uint8_t> bytes = SystemArchive::serialize(sys);
  const std::vector<Section> sections = sections_of(bytes);
  const auto section = [&](const std::string& name) {
    for (const Section& s : sections) {
      if (s.name == name) return s;
    }
    throw std::logic_error("no section " + name);
  };
  // The tracker's state byte out of range (the message counts file bytes up to its end).
  std::vector<std::uint8_t> b = bytes;
  b[section("tracker").content_at] = 9;
  EXPECT_NE(error_of(resealed(b)).find("map.bin: section \"tracker\": tracker state: unknown "
                                       "value 9 (byte " +
                                       std::to_string(section("tracker").content_at + 1) + ")"),
            std::string::npos)
      << error_of(resealed(b));
  // A section's name that is not the one expected at its place.
  b = bytes;
  b[section("sort").frame_at + 8] = 'S';
  EXPECT_NE(error_of(resealed(b)).find("section \"sort\": section name: found \"Sort\""),
            std::string::npos)
      << error_of(resealed(b));
  // A section one byte longer than its content (the next frame's byte taken in): unread.
  b = bytes;
  const Section& sort = section("sort");
  b[sort.content_at - 12] = static_cast<std::uint8_t>(b[sort.content_at - 12] + 1);
  EXPECT_NE(error_of(resealed(b)).find("section \"sort\": end of section: 1 unread bytes"),
            std::string::npos)
      << error_of(resealed(b));
}

TEST(ArchiveRefs, ANewReferenceAfterItsTableWasWrittenIsABug) {
  ArchiveSaveRefs refs;
  auto a = std::make_shared<MapPoint>(0, Eigen::Vector3d::Zero(), 0, 0);
  auto b = std::make_shared<MapPoint>(1, Eigen::Vector3d::Zero(), 0, 0);
  EXPECT_EQ(refs.index(a), 0);
  EXPECT_EQ(refs.index(std::shared_ptr<MapPoint>()), -1);
  ArchiveWriter w;
  a->set_descriptor(cv::Mat::zeros(1, 32, CV_8UC1));
  refs.save_points(w);
  EXPECT_EQ(refs.index(a), 0);  // known: fine
  EXPECT_THROW(refs.index(b), std::logic_error);
}

TEST(SystemArchive, EveryTruncationAndFlippedByteOfAFreshSystemIsRefused) {
  const System sys(small_config(Mode::kMotslam));
  const std::vector<std::uint8_t> bytes = SystemArchive::serialize(sys);
  ASSERT_NE(SystemArchive::deserialize(bytes.data(), bytes.size()), nullptr);
  for (std::size_t n = 0; n < bytes.size(); ++n) {
    const std::vector<std::uint8_t> cut(bytes.begin(), bytes.begin() + static_cast<long>(n));
    EXPECT_NE(error_of(cut), "") << "truncated to " << n;
  }
  for (std::size_t i = 0; i < bytes.size(); ++i) {
    std::vector<std::uint8_t> b = bytes;
    b[i] ^= static_cast<std::uint8_t>(1U << (i % 8));
    EXPECT_NE(error_of(b), "") << "byte " << i << " flipped";
  }
}

TEST(SystemArchive, FilesWriteAtomicallyAndMissingFilesAreIoErrors) {
  System sys(small_config(Mode::kRgbd));
  sys.step(frame_input(0));
  const std::string path = ::testing::TempDir() + "motslam_archive_test.bin";
  SystemArchive::save(sys, path);
  std::unique_ptr<System> loaded = SystemArchive::load(path);
  EXPECT_EQ(SystemArchive::serialize(*loaded), SystemArchive::serialize(sys));
  std::remove(path.c_str());
  try {
    SystemArchive::load(path);
    ADD_FAILURE() << "no error for a missing file";
  } catch (const ArchiveIoError& e) {
    EXPECT_EQ(e.error_number(), ENOENT);
  }
  EXPECT_THROW(SystemArchive::save(sys, ::testing::TempDir() + "no/such/dir/map.bin"),
               ArchiveIoError);
}

}  // namespace
}  // namespace motslam
