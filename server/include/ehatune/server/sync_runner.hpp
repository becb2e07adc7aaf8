#pragma once
/// @file sync_runner.hpp
/// A small bounded pool for the synchronous endpoints (POST /v1/simulate, /v1/ziegler-nichols):
/// the HTTP handler hands the work over and waits for its answer, so handler threads never
/// simulate and a burst of synchronous requests can occupy at most `workers` cores.

#include <condition_variable>
#include <cstddef>
#include <deque>
#include <functional>
#include <future>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <thread>
#include <vector>

namespace ehatune::server {

class SyncRunner {
 public:
  using Work = std::function<nlohmann::json()>;

  /// `workers` threads (at least 1); at most `queue_limit` requests wait beyond them.
  SyncRunner(std::size_t workers, std::size_t queue_limit);
  /// Stops: waiting work is abandoned (its callers get std::future_error), running work finishes.
  ~SyncRunner();
  SyncRunner(const SyncRunner&) = delete;
  SyncRunner& operator=(const SyncRunner&) = delete;

  /// Runs `work` on a worker and returns its answer (rethrowing what it threw); nullopt when
  /// every worker is busy and the queue is full, or the runner is stopping.
  [[nodiscard]] std::optional<nlohmann::json> run(Work work);

  /// Refuses further work and lets the workers exit once the running work is done.
  void stop();

 private:
  void worker_loop();

  std::size_t queue_limit_;
  std::mutex mutex_;
  std::condition_variable ready_;
  std::deque<std::packaged_task<nlohmann::json()>> queue_;
  std::size_t busy_ = 0;  ///< workers running a task
  bool stopping_ = false;
  std::vector<std::thread> workers_;
};

}  // namespace ehatune::server
