#include "motslam/slam/mapping_thread.h"

#include <algorithm>
#include <exception>
#include <utility>

namespace motslam {

MappingThread::MappingThread(LocalMapper& mapper, std::mutex& map_mutex)
    : mapper_(mapper), map_mutex_(map_mutex), thread_([this] { run(); }) {}

MappingThread::~MappingThread() { stop(); }

void MappingThread::insert(std::shared_ptr<KeyFrame> kf) {
  {
    const std::lock_guard<std::mutex> lock(queue_mutex_);
    if (error_) std::rethrow_exception(error_);
    if (stopping_) return;
    queue_.push_back(std::move(kf));
    queued_.store(static_cast<int>(queue_.size()));
    stats_.max_queued = std::max(stats_.max_queued, static_cast<int>(queue_.size()));
    abort_.store(true);
  }
  wake_.notify_one();
}

void MappingThread::interrupt() { abort_.store(true); }

MapperStatus MappingThread::status() const {
  const std::lock_guard<std::mutex> lock(queue_mutex_);
  MapperStatus s;
  s.queued = static_cast<int>(queue_.size());
  s.idle = !busy_ && queue_.empty();
  return s;
}

void MappingThread::wait_idle() const {
  std::unique_lock<std::mutex> lock(queue_mutex_);
  idle_.wait(lock, [this] { return stopping_ || (!busy_ && queue_.empty()); });
  if (error_) std::rethrow_exception(error_);
}

void MappingThread::stop() {
  {
    const std::lock_guard<std::mutex> lock(queue_mutex_);
    stopping_ = true;
    queue_.clear();
    queued_.store(0);
    abort_.store(true);
  }
  wake_.notify_one();
  if (thread_.joinable()) thread_.join();
  idle_.notify_all();
}

LocalMappingStats MappingThread::last_stats() const {
  const std::lock_guard<std::mutex> lock(queue_mutex_);
  return last_stats_;
}

MappingThreadStats MappingThread::stats() const {
  const std::lock_guard<std::mutex> lock(queue_mutex_);
  return stats_;
}

void MappingThread::run() {
  MapSharing sharing;
  sharing.abort = &abort_;
  sharing.queued = &queued_;
  for (;;) {
    std::shared_ptr<KeyFrame> kf;
    {
      std::unique_lock<std::mutex> lock(queue_mutex_);
      wake_.wait(lock, [this] { return stopping_ || !queue_.empty(); });
      if (stopping_) return;
      kf = std::move(queue_.front());
      queue_.pop_front();
      queued_.store(static_cast<int>(queue_.size()));
      busy_ = true;
      // Keyframes inserted from now on abort this one's BA; those before it are its own.
      abort_.store(!queue_.empty());
    }
    LocalMappingStats done;
    std::exception_ptr error;
    {
      std::unique_lock<std::mutex> map_lock(map_mutex_);
      sharing.map_lock = &map_lock;
      // An exception must not end the process from this thread: the next insert or
      // wait_idle rethrows it on the tracking thread.
      try {
        mapper_.process(kf, &sharing);
      } catch (...) {
        error = std::current_exception();
      }
      done = mapper_.last_stats();
      // The keyframe's last reference may go here, under the map lock that guards its points.
      kf.reset();
    }
    {
      const std::lock_guard<std::mutex> lock(queue_mutex_);
      if (error && !error_) error_ = error;
      busy_ = false;
      last_stats_ = done;
      ++stats_.keyframes;
      stats_.aborted_bas += done.aborted_bas;
      stats_.skipped_bas += done.skipped_bas;
      stats_.discarded += done.discarded;
      stats_.seconds.push_back(done.seconds);
    }
    idle_.notify_all();
  }
}

}  // namespace motslam
