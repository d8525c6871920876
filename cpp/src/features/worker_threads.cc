#include "motslam/features/worker_threads.h"

#include <unistd.h>

#include <algorithm>
#include <system_error>

namespace motslam {

WorkerThreads::WorkerThreads() : owner_(getpid()), shared_(std::make_unique<Shared>()) {}

WorkerThreads::~WorkerThreads() {
  if (getpid() != owner_) {
    // A forked child has none of the threads, and its copies of the mutexes and condition
    // variables may show them holding or waiting: touch none of it.
    for (std::thread& t : shared_->threads) t.detach();
    (void)shared_.release();
    return;
  }
  {
    const std::lock_guard<std::mutex> lock(shared_->mutex);
    shared_->stopping = true;
  }
  shared_->wake.notify_all();
  for (std::thread& t : shared_->threads) t.join();
}

int WorkerThreads::run(int helpers, const std::function<void()>& work) {
  if (helpers <= 0 || getpid() != owner_) {
    work();
    return 0;
  }
  Shared& s = *shared_;
  std::unique_lock<std::mutex> call(s.call_mutex, std::try_to_lock);
  if (!call.owns_lock()) {
    work();
    return 0;
  }
  std::unique_lock<std::mutex> lock(s.mutex);
  while (static_cast<int>(s.threads.size()) < helpers) {
    const int index = static_cast<int>(s.threads.size());
    try {
      s.threads.emplace_back([&s, index] { loop(s, index); });
    } catch (const std::system_error&) {
      break;
    }
  }
  s.active = std::min(helpers, static_cast<int>(s.threads.size()));
  s.pending = s.active;
  s.work = &work;
  ++s.generation;
  lock.unlock();
  s.wake.notify_all();
  work();
  lock.lock();
  s.done.wait(lock, [&s] { return s.pending == 0; });
  s.work = nullptr;
  return s.active;
}

void WorkerThreads::loop(Shared& s, int index) {
  long seen = 0;
  std::unique_lock<std::mutex> lock(s.mutex);
  for (;;) {
    s.wake.wait(lock, [&] { return s.stopping || s.generation != seen; });
    if (s.stopping) return;
    seen = s.generation;
    if (index >= s.active) continue;
    const std::function<void()>* work = s.work;
    lock.unlock();
    (*work)();
    lock.lock();
    if (--s.pending == 0) s.done.notify_one();
  }
}

}  // namespace motslam
