#include "ehatune/server/job_leases.hpp"

#include <algorithm>

#include "ehatune/server/store_error.hpp"

namespace ehatune::server {

LeaseKeeper::LeaseKeeper(SharedJobStore& store, std::function<void()> probe,
                         std::function<void(const LeaseRenewal&)> on_renewal)
    : store_(store), probe_(std::move(probe)), on_renewal_(std::move(on_renewal)) {
  thread_ = std::thread([this] { loop(); });
}

LeaseKeeper::~LeaseKeeper() {
  stop();
}

void LeaseKeeper::stop() {
  {
    const std::lock_guard lock(mutex_);
    stopping_ = true;
  }
  wake_.notify_all();
  if (thread_.joinable()) thread_.join();
}

void LeaseKeeper::loop() {
  const auto period = std::max(store_.lease_duration() / 3, std::chrono::milliseconds(50));
  std::unique_lock lock(mutex_);
  while (!wake_.wait_for(lock, period, [&] { return stopping_; })) {
    lock.unlock();
    LeaseRenewal renewal;
    try {
      if (probe_) probe_();
      renewal = store_.renew_leases();
    } catch (const std::exception&) {
      // The database is unreachable (StoreError) or refused: leases it has not renewed for a
      // whole period are given up here before the database hands them to another replica.
      renewal = LeaseRenewal{};
      renewal.lost = store_.overdue_leases();
    }
    if (!renewal.lost.empty() || !renewal.cancel_requested.empty()) on_renewal_(renewal);
    lock.lock();
  }
}

}  // namespace ehatune::server
