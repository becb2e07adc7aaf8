#include "ehatune/server/sync_runner.hpp"

#include <algorithm>

namespace ehatune::server {

SyncRunner::SyncRunner(std::size_t workers, std::size_t queue_limit) : queue_limit_(queue_limit) {
  for (std::size_t i = 0; i < std::max<std::size_t>(workers, 1); ++i) {
    workers_.emplace_back([this] { worker_loop(); });
  }
}

SyncRunner::~SyncRunner() {
  stop();
  for (std::thread& t : workers_) t.join();
}

std::optional<nlohmann::json> SyncRunner::run(Work work) {
  std::packaged_task<nlohmann::json()> task(std::move(work));
  std::future<nlohmann::json> answer = task.get_future();
  {
    const std::lock_guard lock(mutex_);
    if (stopping_ || busy_ + queue_.size() >= workers_.size() + queue_limit_) return std::nullopt;
    queue_.push_back(std::move(task));
  }
  ready_.notify_one();
  return answer.get();
}

void SyncRunner::stop() {
  {
    const std::lock_guard lock(mutex_);
    stopping_ = true;
  }
  ready_.notify_all();
}

void SyncRunner::worker_loop() {
  for (;;) {
    std::packaged_task<nlohmann::json()> task;
    {
      std::unique_lock lock(mutex_);
      ready_.wait(lock, [&] { return stopping_ || !queue_.empty(); });
      if (stopping_) {
        queue_.clear();  // abandoned: their futures report broken_promise
        return;
      }
      task = std::move(queue_.front());
      queue_.pop_front();
      ++busy_;
    }
    task();
    const std::lock_guard lock(mutex_);
    --busy_;
  }
}

}  // namespace ehatune::server
