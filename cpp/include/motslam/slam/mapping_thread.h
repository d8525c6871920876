#pragma once

// Local mapping on its own thread (Config.mapping "thread"), as ORB-SLAM3's LocalMapping::Run:
// the tracking thread hands each new keyframe over (insert) and goes on with the next frame;
// this thread runs LocalMapper::process on the keyframes in order.
//
// Locks, each named by what it guards (docs/design.md, "Mapping on its own thread"):
//  - the map lock (the System's, passed in): the Map with its keyframes, points, observations
//    and covisibility graph, the ObjectMap, the object tracker's state and the LocalMapper's.
//    The tracking thread holds it from the camera tracking to the end of its step; this thread
//    holds it for all of process() but the BA solves (local_bundle_adjustment.h) and the
//    triangulation searches (on copies), so a step waits for the mapper's bookkeeping, never
//    for a solve.
//  - queue_mutex_: the keyframe queue, the busy flag, the counters and the last stats. It is
//    never held while the map lock is taken, so the two cannot deadlock.
// The abort flag (ORB-SLAM's mbAbortBA) is an atomic: insert and interrupt set it, the running
// BA's iteration callback reads it.

#include <atomic>
#include <condition_variable>
#include <deque>
#include <exception>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

#include "motslam/map/keyframe.h"
#include "motslam/slam/local_mapper.h"
#include "motslam/slam/tracker.h"

namespace motslam {

/// Totals over the thread's life (System.mapping_thread_stats in Python).
struct MappingThreadStats {
  int keyframes = 0;    ///< keyframes processed (discarded ones included)
  int aborted_bas = 0;  ///< local BAs stopped by a newer keyframe
  int skipped_bas = 0;  ///< keyframes whose fusion, BA and culling were skipped
  int discarded = 0;    ///< keyframes dropped because a new map replaced theirs
  int max_queued = 0;   ///< the most keyframes waiting at once
  std::vector<double> seconds;  ///< wall time of each keyframe's process(), in order
};

class MappingThread {
 public:
  /// The most keyframes waiting before the tracker refuses one while the mapper is busy
  /// (ORB-SLAM's rule for stereo and RGB-D: KeyframesInQueue() < 3).
  static constexpr int kQueueCapacity = 3;

  /// Starts the thread. `mapper` and `map_mutex` must outlive this object.
  MappingThread(LocalMapper& mapper, std::mutex& map_mutex);
  /// stop().
  ~MappingThread();
  MappingThread(const MappingThread&) = delete;
  MappingThread& operator=(const MappingThread&) = delete;

  /// Queues `kf` (already in the map) and interrupts a running BA. Never waits for the mapper;
  /// call without holding the map lock or queue_mutex_. Rethrows an exception that an
  /// earlier process() threw on the mapping thread (so does wait_idle).
  void insert(std::shared_ptr<KeyFrame> kf);
  /// Stops a running BA (the tracker wanted a keyframe the mapper could not take yet).
  void interrupt();
  MapperStatus status() const;
  /// Blocks until the queue is empty and no keyframe is being processed (save, readers).
  /// Call without holding the map lock.
  void wait_idle() const;
  /// Aborts a running BA, drops the keyframes still queued and joins the thread: after it the
  /// map is the mapper's no longer. Idempotent.
  void stop();

  LocalMappingStats last_stats() const;
  MappingThreadStats stats() const;

 private:
  void run();

  LocalMapper& mapper_;
  std::mutex& map_mutex_;
  mutable std::mutex queue_mutex_;
  std::condition_variable wake_;          // a keyframe queued, or stop
  mutable std::condition_variable idle_;  // the mapper went idle
  std::deque<std::shared_ptr<KeyFrame>> queue_;
  bool busy_ = false;
  bool stopping_ = false;
  std::atomic<bool> abort_{false};
  std::atomic<int> queued_{0};  // queue_.size(), readable without queue_mutex_ by process()
  std::exception_ptr error_;  // the first exception of process(), for the tracking thread
  LocalMappingStats last_stats_;
  MappingThreadStats stats_;
  std::thread thread_;  // last: started after every member above is constructed
};

}  // namespace motslam
