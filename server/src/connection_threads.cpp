#include "connection_threads.hpp"

#include <algorithm>
#include <chrono>

namespace ehatune::server::detail {

ConnectionThreads::ConnectionThreads(std::size_t warm, std::size_t max_threads)
    : warm_(warm), max_threads_(std::max<std::size_t>(max_threads, 1)) {}

ConnectionThreads::~ConnectionThreads() {
  shutdown();
}

void ConnectionThreads::enqueue(std::function<void()> fn) {
  const std::lock_guard lock(mutex_);
  reap();
  jobs_.push_back(std::move(fn));
  if (idle_ < jobs_.size() && threads_.size() < max_threads_) {
    threads_.emplace_back([this] { work(); });
  }
  ready_.notify_one();
}

void ConnectionThreads::shutdown() {
  std::list<std::thread> threads;
  {
    const std::lock_guard lock(mutex_);
    stop_ = true;
    reap();
    threads.swap(threads_);
  }
  ready_.notify_all();
  for (std::thread& t : threads) t.join();
}

void ConnectionThreads::reap() {
  for (std::thread& t : ended_) t.join();
  ended_.clear();
}

void ConnectionThreads::work() {
  std::unique_lock lock(mutex_);
  for (;;) {
    ++idle_;
    const bool woken =
        ready_.wait_for(lock, std::chrono::seconds(30), [&] { return stop_ || !jobs_.empty(); });
    --idle_;
    if (jobs_.empty()) {
      if (stop_) return;
      if (!woken && threads_.size() > warm_) {
        // Idle for long: this thread ends (joined by the next enqueue or the shutdown).
        const auto self = std::find_if(threads_.begin(), threads_.end(), [](const std::thread& t) {
          return t.get_id() == std::this_thread::get_id();
        });
        if (self != threads_.end()) {
          ended_.splice(ended_.end(), threads_, self);
          return;
        }
      }
      continue;
    }
    std::function<void()> fn = std::move(jobs_.front());
    jobs_.pop_front();
    lock.unlock();
    fn();
    fn = nullptr;
    lock.lock();
  }
}

}  // namespace ehatune::server::detail
