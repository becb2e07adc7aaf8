#pragma once
// A thread pool that grows on demand: a task waits for no other task.

#include <condition_variable>
#include <cstddef>
#include <deque>
#include <functional>
#include <list>
#include <mutex>
#include <thread>

// After Eigen (through the core headers): <resolv.h>, which httplib.h includes, defines `_res`.
#include <httplib.h>

namespace ehatune::server::detail {

/// A thread per task: grows on demand up to `max_threads` (beyond that, tasks queue), keeps
/// `warm` idle threads; a thread idle for 30 s beyond those ends. cpp-httplib's task queue of
/// accepted connections, and the threads of requests that hold theirs for long.
class ConnectionThreads final : public httplib::TaskQueue {
 public:
  ConnectionThreads(std::size_t warm, std::size_t max_threads);
  ~ConnectionThreads() override;
  void enqueue(std::function<void()> fn) override;
  /// Runs the tasks queued, then joins every thread.
  void shutdown() override;

 private:
  void work();
  void reap();  // joins the threads that ended; under mutex_

  std::size_t warm_;
  std::size_t max_threads_;
  std::mutex mutex_;
  std::condition_variable ready_;
  std::deque<std::function<void()>> jobs_;
  std::list<std::thread> threads_;
  std::list<std::thread> ended_;
  std::size_t idle_ = 0;
  bool stop_ = false;
};

}  // namespace ehatune::server::detail
