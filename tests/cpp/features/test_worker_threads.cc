// WorkerThreads: work runs on the caller and its helpers at the same time, every call waits
// for all of them, a concurrent or forked call runs alone, and destruction ends the threads.

#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <new>
#include <set>
#include <thread>

#include "motslam/features/worker_threads.h"

namespace motslam {
namespace {

// Each call waits until `n` calls are inside at once (or a timeout): true when they were.
class Rendezvous {
 public:
  explicit Rendezvous(int n) : n_(n) {}
  bool arrive() {
    std::unique_lock<std::mutex> lock(mutex_);
    ids_.insert(std::this_thread::get_id());
    if (++inside_ == n_) all_.notify_all();
    return all_.wait_for(lock, std::chrono::seconds(10), [this] { return inside_ >= n_; });
  }
  size_t distinct_threads() {
    const std::lock_guard<std::mutex> lock(mutex_);
    return ids_.size();
  }

 private:
  const int n_;
  std::mutex mutex_;
  std::condition_variable all_;
  int inside_ = 0;
  std::set<std::thread::id> ids_;
};

TEST(WorkerThreads, RunsOnTheCallerAndItsHelpersAtOnce) {
  WorkerThreads workers;
  for (const int helpers : {1, 3, 2}) {
    Rendezvous meet(1 + helpers);
    std::atomic<int> met{0};
    EXPECT_EQ(workers.run(helpers, [&] { met += meet.arrive() ? 1 : 0; }), helpers);
    EXPECT_EQ(met.load(), 1 + helpers) << "every call saw the others inside: they overlapped";
    EXPECT_EQ(meet.distinct_threads(), static_cast<size_t>(1 + helpers));
  }
  std::thread::id ran_on;
  EXPECT_EQ(workers.run(0, [&] { ran_on = std::this_thread::get_id(); }), 0);
  EXPECT_EQ(ran_on, std::this_thread::get_id());
}

TEST(WorkerThreads, EveryCallWaitsForAllItsWork) {
  WorkerThreads workers;
  std::atomic<long> calls{0};
  for (int k = 0; k < 3000; ++k) {
    const int helpers = 1 + k % 3;
    const long before = calls.load();
    const int used = workers.run(helpers, [&] { ++calls; });
    ASSERT_EQ(used, helpers);
    ASSERT_EQ(calls.load() - before, 1 + helpers) << "call " << k;
  }
}

TEST(WorkerThreads, ACallDuringAnotherRunsAlone) {
  WorkerThreads workers;
  std::mutex m;
  std::condition_variable cv;
  bool inner_done = false;
  int inner_used = -1;
  std::atomic<bool> first{true};
  workers.run(1, [&] {
    if (!first.exchange(false)) return;  // the helper's share
    std::thread other([&] {
      const int used = workers.run(1, [] {});
      const std::lock_guard<std::mutex> lock(m);
      inner_used = used;
      inner_done = true;
      cv.notify_all();
    });
    std::unique_lock<std::mutex> lock(m);
    cv.wait_for(lock, std::chrono::seconds(10), [&] { return inner_done; });
    lock.unlock();
    other.join();
  });
  EXPECT_TRUE(inner_done);
  EXPECT_EQ(inner_used, 0);
}

TEST(WorkerThreads, AForkedChildRunsAloneAndEnds) {
#if defined(__SANITIZE_THREAD__)
  GTEST_SKIP() << "fork in a threaded process is outside ThreadSanitizer's support";
#else
  WorkerThreads workers;
  workers.run(2, [] {});  // the threads exist before the fork
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    alarm(10);  // a hang ends the child by SIGALRM, which the parent reports
    int calls = 0;
    const int used = workers.run(2, [&] { ++calls; });
    workers.~WorkerThreads();
    new (&workers) WorkerThreads();  // the parent's copy is destroyed at scope end
    _exit(used == 0 && calls == 1 ? 0 : 1);
  }
  int status = 0;
  ASSERT_EQ(waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFEXITED(status)) << "the child hung or crashed (signal "
                                 << (WIFSIGNALED(status) ? WTERMSIG(status) : 0) << ")";
  EXPECT_EQ(WEXITSTATUS(status), 0);
  EXPECT_EQ(workers.run(2, [] {}), 2) << "the parent's threads still serve";
#endif
}

}  // namespace
}  // namespace motslam
