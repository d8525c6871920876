// Local mapping on its own thread (Config.mapping "thread", slam/mapping_thread.h) on the sliding
// plane: it tracks as well as inline against the ground truth, a BA is interrupted when keyframes
// come fast, save and reading wait for the mapper, and a System destroyed mid-BA stops cleanly.
// scripts/tsan.sh runs these tests under ThreadSanitizer.

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <thread>
#include <vector>

#include "motslam/io/system_archive.h"
#include "motslam/system.h"
#include "test_sliding_plane.h"

namespace motslam {
namespace {

using testing::sliding_config;
using testing::sliding_frame;
using testing::sliding_x;

constexpr int kFrames = 25;

// RMS camera position error against the truth (m) over the refined trajectory, after every
// step: the trajectory starts at frame 0 (metric depth, so no alignment).
double camera_ate(const System& system) {
  const std::vector<double> t = system.timestamps();
  const std::vector<SE3> T = system.trajectory();
  double sum = 0.0;
  for (std::size_t i = 0; i < T.size(); ++i) {
    const int k = static_cast<int>(std::lround(t[i] / 0.1));
    const Eigen::Vector3d truth(sliding_x(k), 0.0, 0.0);
    sum += (T[i].translation() - truth).squaredNorm();
  }
  return std::sqrt(sum / static_cast<double>(T.size()));
}

Config thread_config() {
  Config c = sliding_config(Mode::kMotslam);
  c.mapping = Mapping::kThread;
  return c;
}

TEST(MappingThread, TracksWithinTwiceTheInlineError) {
  System inline_system(sliding_config(Mode::kMotslam));
  System thread_system(thread_config());
  int thread_ok = 0, thread_keyframes = 0;
  for (int k = 0; k < kFrames; ++k) {
    inline_system.step(sliding_frame(k));
    const StepResult r = thread_system.step(sliding_frame(k));
    thread_ok += r.state == TrackingState::kOk ? 1 : 0;
    thread_keyframes += r.is_keyframe ? 1 : 0;
  }
  EXPECT_GE(thread_ok, kFrames - 1);
  EXPECT_EQ(thread_system.timestamps().size(), static_cast<std::size_t>(kFrames));
  const double e_inline = camera_ate(inline_system), e_thread = camera_ate(thread_system);
  // A plane tracked with exact depth: both stay at millimetres over 3.8 m; the threaded
  // keyframes are fewer and their BAs may be cut short, hence the factor (and a 5 mm floor).
  std::printf("ATE inline %.4f m, thread %.4f m (%d keyframes)\n", e_inline, e_thread,
              thread_keyframes);
  EXPECT_LT(e_inline, 0.03);
  EXPECT_LT(e_thread, std::max(2.0 * e_inline, 0.01)) << "inline " << e_inline;
  // Every keyframe the steps made was mapped: the readers waited for the thread.
  const MappingThreadStats st = thread_system.mapping_thread_stats();
  EXPECT_EQ(st.keyframes, thread_keyframes);
  EXPECT_EQ(static_cast<int>(st.seconds.size()), st.keyframes);
  EXPECT_LE(st.max_queued, MappingThread::kQueueCapacity + 1);
  EXPECT_EQ(inline_system.mapping_thread_stats().keyframes, 0);
}

TEST(MappingThread, NewKeyframesInterruptTheBundleAdjustment) {
  // Many iterations, and every frame a keyframe candidate (fps 1: ORB-SLAM's c1a, "a second
  // since the last keyframe", holds at every frame): the BAs outlast the steps.
  // Whether a keyframe lands during a solve is timing, so up to twenty runs; the tolerance
  // 1e-12 keeps each solve running to its cap, as Config's 1e-3 stops it within a few steps.
  Config c = thread_config();
  c.ba_iterations_robust = 200;
  c.ba_iterations_refine = 200;
  c.ba_function_tolerance = 1e-12;
  c.keyframe_ratio = 1.0;
  c.fps = 1.0;
  int interrupted = 0;
  for (int run = 0; run < 20 && interrupted == 0; ++run) {
    System system(c);
    int keyframes = 0;
    for (int k = 0; k < kFrames; ++k) keyframes += system.step(sliding_frame(k)).is_keyframe;
    (void)system.num_keyframes();  // waits for the mapper
    const MappingThreadStats st = system.mapping_thread_stats();
    EXPECT_EQ(st.keyframes, keyframes);
    EXPECT_LT(camera_ate(system), 0.05);
    interrupted = st.aborted_bas + st.skipped_bas;
    std::printf("interrupt: %d keyframes, %d aborted, %d skipped, ATE %.4f m\n", st.keyframes,
                st.aborted_bas, st.skipped_bas, camera_ate(system));
  }
  EXPECT_GT(interrupted, 0) << "twenty runs, no BA interrupted";
}

TEST(MappingThread, SaveWaitsForTheMapperAndTheCopyContinues) {
  System system(thread_config());
  constexpr int kSaveAt = 12;
  for (int k = 0; k < kSaveAt; ++k) system.step(sliding_frame(k));
  // Straight after the steps the mapper is likely still busy: serialize waits for it, so the
  // file holds every keyframe mapped, and saving again gives the same bytes.
  const std::vector<std::uint8_t> bytes = SystemArchive::serialize(system);
  EXPECT_EQ(SystemArchive::serialize(system), bytes);
  std::unique_ptr<System> loaded = SystemArchive::deserialize(bytes.data(), bytes.size());
  EXPECT_EQ(loaded->config().mapping, Mapping::kThread);
  EXPECT_EQ(loaded->keyframe_ids(), system.keyframe_ids());
  EXPECT_EQ(loaded->map_points(), system.map_points());
  int ok = 0;
  for (int k = kSaveAt; k < kFrames; ++k) {
    ok += loaded->step(sliding_frame(k)).state == TrackingState::kOk ? 1 : 0;
  }
  EXPECT_GE(ok, kFrames - kSaveAt - 1);
  EXPECT_LT(camera_ate(*loaded), 0.02);
}

TEST(MappingThread, DestroyedWhileMappingStopsCleanly) {
  // Destroyed straight after a keyframe step, the mapper mid-process; and with keyframes queued.
  // The destructor aborts the running BA rather than waiting for its 200 iterations.
  for (int frames : {2, 6, 10}) {
    Config c = thread_config();
    c.ba_iterations_robust = 200;
    c.ba_iterations_refine = 200;
    auto system = std::make_unique<System>(c);
    for (int k = 0; k < frames; ++k) system->step(sliding_frame(k));
    const auto t0 = std::chrono::steady_clock::now();
    system.reset();
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    EXPECT_LT(seconds, 2.0) << frames << " frames";
  }
}

TEST(MappingThread, ReadersFromAnotherThreadSeeAConsistentMap) {
  // A reader polling while steps and the mapper run (the Python GIL is released in both).
  System system(thread_config());
  std::atomic<bool> done{false};
  int reads = 0;
  std::thread reader([&] {
    while (!done.load()) {
      const std::vector<SE3> T = system.trajectory();
      for (const SE3& pose : T) ASSERT_TRUE(pose.translation().allFinite());
      ++reads;
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
  });
  for (int k = 0; k < kFrames; ++k) system.step(sliding_frame(k));
  done.store(true);
  reader.join();
  EXPECT_GT(reads, 0);
  EXPECT_LT(camera_ate(system), 0.02);
}

}  // namespace
}  // namespace motslam
