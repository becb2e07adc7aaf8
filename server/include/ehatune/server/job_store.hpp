#pragma once
/// @file job_store.hpp
/// Where jobs live. The job manager owns one store and is its only writer; HTTP readers go through
/// the manager. Implementations serialise their own access, so every call is a short critical
/// section and readers always get copies.
///
/// Two implementations: in memory (jobs end with the process) and SQLite (sqlite_job_store.hpp,
/// what `ehatune serve` uses). A persistent store checkpoints the swarm `record_iteration`
/// receives, in the same transaction as that iteration's history, and a restarted service resumes
/// each unfinished job from its last checkpoint (`unfinished`, `rewind`). Writes that the store
/// cannot make throw StoreError (store_error.hpp), which the HTTP layer answers with 503.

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
#include "ehatune/server/store_error.hpp"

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

/// Where a job found unfinished at start continues.
struct ResumePoint {
  std::optional<SwarmState> swarm;    ///< the last checkpoint; nullopt: the job starts afresh
  std::vector<HistoryEntry> history;  ///< the entries kept: iterations 1 .. swarm->iteration
  double elapsed_seconds = 0.0;       ///< the job's running time up to the checkpoint (0 afresh)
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

  /// Status running; `started_at` unless the job started before (a resumed job keeps its own).
  virtual void mark_running(std::string_view id, TimePoint started_at) = 0;
  virtual void mark_cancel_requested(std::string_view id) = 0;
  /// Appends one history entry and updates progress and best. `swarm` is the state after that
  /// iteration: the checkpoint a persistent store keeps to resume the job.
  virtual void record_iteration(std::string_view id, const IterationUpdate& update,
                                const SwarmState& swarm) = 0;
  virtual void finish(std::string_view id, const JobOutcome& outcome) = 0;

  /// History entries with `iteration > since`, in order, as they were recorded (iteration and
  /// text, never parsed back); nullopt for an unknown job.
  [[nodiscard]] virtual std::optional<std::vector<HistoryEntry>> history(
      std::string_view id, std::size_t since) const = 0;
  /// The result document's JSON text, as the store wrote it once when the job finished; nullopt
  /// for an unknown job or one without a result.
  [[nodiscard]] virtual std::optional<std::string> result(std::string_view id) const = 0;

  /// True when jobs outlive the process: a restarted service resumes the unfinished ones, so a
  /// shutdown leaves them queued or running instead of cancelling them.
  [[nodiscard]] virtual bool durable() const = 0;
  /// Jobs that are queued or running, in sequence order (what a restarted service takes up).
  [[nodiscard]] virtual std::vector<JobSummary> unfinished() const = 0;
  /// Prepares an unfinished job to run again: drops the history after its last checkpoint,
  /// sets its progress and best back to that checkpoint and its status to queued, and returns
  /// the checkpoint with the history kept. Without a checkpoint the job starts afresh.
  virtual ResumePoint rewind(std::string_view id) = 0;
  /// Leaves a running job resumable (a graceful shutdown stopped it between iterations): its
  /// status stays running, and `swarm` (the state after its last recorded iteration) becomes
  /// its checkpoint.
  virtual void suspend(std::string_view id, const std::optional<SwarmState>& swarm) = 0;
  /// Deletes a finished job with its history and result; false when it is unknown or has not
  /// finished. Its id is never given again.
  virtual bool purge(std::string_view id) = 0;
  /// Deletes the finished jobs that finished before `cutoff`; returns how many.
  virtual std::size_t purge_finished_before(TimePoint cutoff) = 0;
  /// Makes one small committed write that changes nothing, to learn whether the store can write
  /// again after a failure; throws StoreError when it still cannot.
  virtual void probe_write() = 0;
};

/// A store in memory, guarded by one mutex. Jobs are lost when the process ends.
[[nodiscard]] std::unique_ptr<JobStore> make_memory_job_store();

}  // namespace ehatune::server
