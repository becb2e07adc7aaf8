#include "ehatune/server/store_health.hpp"

#include <chrono>
#include <type_traits>

namespace ehatune::server {

template <class Write>
decltype(auto) HealthTrackingStore::write(Write&& w) {
  try {
    if constexpr (std::is_void_v<std::invoke_result_t<Write>>) {
      w();
      note_written();
    } else {
      auto result = w();
      note_written();
      return result;
    }
  } catch (const StoreError& e) {
    note_refused(e);
    throw;
  }
}

void HealthTrackingStore::note_written() {
  const std::lock_guard lock(mutex_);
  health_.writable = true;
  health_.kind.clear();
  health_.error.clear();
  health_.since.reset();
}

void HealthTrackingStore::note_refused(const StoreError& e) {
  const std::lock_guard lock(mutex_);
  if (health_.writable) health_.since = std::chrono::system_clock::now();
  health_.writable = false;
  health_.kind = std::string(to_string(e.kind()));
  health_.error = e.what();
  ++health_.failed_writes;
}

StoreHealth HealthTrackingStore::health() const {
  const std::lock_guard lock(mutex_);
  return health_;
}

JobSummary HealthTrackingStore::insert(const NewJob& job) {
  return write([&] { return ForwardingJobStore::insert(job); });
}

void HealthTrackingStore::mark_running(std::string_view id, TimePoint started_at) {
  write([&] { ForwardingJobStore::mark_running(id, started_at); });
}

void HealthTrackingStore::mark_cancel_requested(std::string_view id) {
  write([&] { ForwardingJobStore::mark_cancel_requested(id); });
}

void HealthTrackingStore::record_iteration(std::string_view id, const IterationUpdate& update,
                                           const SwarmState& swarm) {
  write([&] { ForwardingJobStore::record_iteration(id, update, swarm); });
}

void HealthTrackingStore::finish(std::string_view id, const JobOutcome& outcome) {
  write([&] { ForwardingJobStore::finish(id, outcome); });
}

ResumePoint HealthTrackingStore::rewind(std::string_view id) {
  return write([&] { return ForwardingJobStore::rewind(id); });
}

void HealthTrackingStore::suspend(std::string_view id, const std::optional<SwarmState>& swarm) {
  write([&] { ForwardingJobStore::suspend(id, swarm); });
}

bool HealthTrackingStore::purge(std::string_view id) {
  return write([&] { return ForwardingJobStore::purge(id); });
}

std::size_t HealthTrackingStore::purge_finished_before(TimePoint cutoff) {
  return write([&] { return ForwardingJobStore::purge_finished_before(cutoff); });
}

void HealthTrackingStore::probe_write() {
  write([&] { ForwardingJobStore::probe_write(); });
}

}  // namespace ehatune::server
