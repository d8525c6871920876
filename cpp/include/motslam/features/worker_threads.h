#pragma once

// Helper threads that stay up between calls, for the extractor's pyramid levels. The extractor
// used to start a std::thread per frame. Linux places a new thread by the cores' recent load,
// and with the mapping thread's recent work counted on the other core it often put the helper
// beside the caller, so the levels ran one after another. A sleeping thread that is woken goes
// to an idle core.

#include <sys/types.h>

#include <condition_variable>
#include <functional>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

namespace motslam {

class WorkerThreads {
 public:
  WorkerThreads();
  /// Stops and joins the threads (in a forked child, which has none of them, lets them go).
  ~WorkerThreads();
  WorkerThreads(const WorkerThreads&) = delete;
  WorkerThreads& operator=(const WorkerThreads&) = delete;

  /// Runs `work` on the calling thread and at the same time on up to `helpers` worker threads
  /// (started on first need; one the system refuses is skipped), and returns once every one of
  /// them has returned; the number of helpers that took part. `work` must not throw. One call
  /// at a time: a call made while another runs, or in a forked child, runs `work` on the
  /// caller alone.
  int run(int helpers, const std::function<void()>& work);

 private:
  // Everything the threads share, on the heap: a forked child leaks it rather than destroy
  // condition variables that the parent's (absent) threads were waiting on, which blocks.
  struct Shared {
    std::mutex call_mutex;  // held for a whole run()
    std::mutex mutex;       // guards everything below
    std::condition_variable wake, done;
    const std::function<void()>* work = nullptr;
    long generation = 0;  // one per run() that uses helpers
    int active = 0;       // helpers asked to run work: those with index < active
    int pending = 0;      // of those, the ones still running it
    bool stopping = false;
    std::vector<std::thread> threads;
  };
  static void loop(Shared& shared, int index);

  const pid_t owner_;  // the process that started the threads
  std::unique_ptr<Shared> shared_;
};

}  // namespace motslam
