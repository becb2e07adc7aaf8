#pragma once
/// @file store_health.hpp
/// Whether the job store can write. The job manager sees every write it makes through a
/// HealthTrackingStore: a write that throws StoreError marks the store unwritable (with the
/// reason and since when), the next write that goes through marks it writable again. /readyz
/// and /metrics report it; the manager parks the jobs a failed write interrupted and takes them
/// up again once a write goes through (job_manager.hpp, "Store outages").

#include <cstdint>
#include <mutex>
#include <optional>
#include <string>

#include "ehatune/server/forwarding_job_store.hpp"

namespace ehatune::server {

struct StoreHealth {
  bool writable = true;
  std::string kind;                 ///< of the last failed write: "full", "read_only", ...
  std::string error;                ///< its message; both empty while writable
  std::optional<TimePoint> since;   ///< when writes began to fail
  std::uint64_t failed_writes = 0;  ///< writes refused since the start
};

class HealthTrackingStore final : public ForwardingJobStore {
 public:
  explicit HealthTrackingStore(std::unique_ptr<JobStore> inner)
      : ForwardingJobStore(std::move(inner)) {}

  [[nodiscard]] StoreHealth health() const;

  JobSummary insert(const NewJob& job) override;
  void mark_running(std::string_view id, TimePoint started_at) override;
  void mark_cancel_requested(std::string_view id) override;
  void record_iteration(std::string_view id, const IterationUpdate& update,
                        const SwarmState& swarm) override;
  void finish(std::string_view id, const JobOutcome& outcome) override;
  ResumePoint rewind(std::string_view id) override;
  void suspend(std::string_view id, const std::optional<SwarmState>& swarm) override;
  bool purge(std::string_view id) override;
  std::size_t purge_finished_before(TimePoint cutoff) override;
  void probe_write() override;

 private:
  /// Runs one write of the inner store and notes what it tells of the store's health.
  template <class Write>
  decltype(auto) write(Write&& w);
  void note_written();
  void note_refused(const StoreError& e);

  mutable std::mutex mutex_;
  StoreHealth health_;
};

}  // namespace ehatune::server
