#pragma once
/// @file job_store.hpp
/// Where jobs live. The job manager owns one store and is its only writer; HTTP readers go through
/// the manager. Implementations serialise their own access, so every call is a short critical
/// section and readers always get copies.
///
/// The in-memory store is the only one today. The seam is shaped for a persistent store (a later
/// issue adds SQLite): `record_iteration` receives the swarm after every iteration so such a store
/// can checkpoint it and a restarted service can resume the job from its last iteration.

#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string_view>
#include <vector>

#include "ehatune/core/pso.hpp"
#include "ehatune/server/job_record.hpp"

namespace ehatune::server {

/// Which jobs to list: newest first, optionally one status, older than a cursor.
struct JobQuery {
  std::optional<JobStatus> status;
  std::optional<std::uint64_t> before_sequence;  ///< only jobs with a smaller sequence
  std::size_t limit = 20;
};

/// One page of a listing.
struct JobPage {
  std::vector<JobSummary> jobs;
  bool more = false;  ///< further jobs match after the last one
};

/// Number of jobs in each status, indexed like kJobStatuses.
struct JobCounts {
  std::array<std::size_t, kJobStatuses.size()> by_status{};
  [[nodiscard]] std::size_t of(JobStatus status) const {
    return by_status[static_cast<std::size_t>(status)];
  }
};

class JobStore {
 public:
  virtual ~JobStore() = default;

  /// Stores a queued job and gives it the next sequence number and id.
  virtual JobSummary insert(const NewJob& job) = 0;
  [[nodiscard]] virtual std::optional<JobSummary> find(std::string_view id) const = 0;
  [[nodiscard]] virtual std::optional<JobSummary> find_by_idempotency_key(
      std::string_view key) const = 0;
  [[nodiscard]] virtual JobPage list(const JobQuery& query) const = 0;
  [[nodiscard]] virtual JobCounts counts() const = 0;

  virtual void mark_running(std::string_view id, TimePoint started_at) = 0;
  virtual void mark_cancel_requested(std::string_view id) = 0;
  /// Appends one history entry and updates progress and best. `swarm` is the state after that
  /// iteration: the checkpoint a persistent store keeps to resume the job.
  virtual void record_iteration(std::string_view id, const IterationUpdate& update,
                                const SwarmState& swarm) = 0;
  virtual void finish(std::string_view id, const JobOutcome& outcome) = 0;

  /// History entries with `iteration > since`, in order; nullopt for an unknown job.
  [[nodiscard]] virtual std::optional<std::vector<nlohmann::json>> history(
      std::string_view id, std::size_t since) const = 0;
  /// The result document; nullopt for an unknown job or one without a result.
  [[nodiscard]] virtual std::optional<nlohmann::json> result(std::string_view id) const = 0;
};

/// A store in memory, guarded by one mutex. Jobs are lost when the process ends.
[[nodiscard]] std::unique_ptr<JobStore> make_memory_job_store();

}  // namespace ehatune::server
