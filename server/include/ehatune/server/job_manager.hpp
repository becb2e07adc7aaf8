#pragma once
/// @file job_manager.hpp
/// The job manager: a queue of tuning jobs and up to K runner threads that take jobs from it and
/// run them through ehatune::run_tuning, all on one oneTBB worker pool.
///
/// Threads. Each runner is a plain std::thread waiting on the queue. A job's BatchEvaluator owns
/// its own tbb::task_arena (as many slots as `threads`) and every batch its own
/// task_group_context, so the running jobs share the pool's workers: every job keeps at least its
/// runner thread and one big job cannot starve the others. The pool itself is capped at `threads`
/// with a tbb::global_control while the manager lives.
///
/// Progress. run_tuning calls back after every iteration; the callback turns the report into a
/// history entry (the same serialiser `ehatune tune` uses), serialised once (HistoryEntry), and
/// writes it to the store under the store's short lock, then appends it to the job's history in
/// memory. Readers copy from the store's read path (history texts are spliced, never parsed
/// back), from the manager's summary cache, which keeps each job's summary until that job
/// changes, or, for the history of a job running here, from that in-memory copy (always exactly
/// what the store has). Nobody but the runners ever simulates.
///
/// Locks. No reader waits for a store write: the manager's own lock is never held across a store
/// call that writes (submissions, cancellations, purges, a job's end, the store watcher's probes
/// and rewinds and the shutdown decide under it, write outside it, and publish under it after);
/// readers take only short locks of their own (the queue's published view, the summary cache, a
/// running job's history) and the store's read connections.
///
/// Cancellation. Each job has a CancelToken, which the core checks between iterations, per
/// candidate and every control period of a simulation; a cancelled job ends `cancelled` within one
/// iteration and keeps its history (and the response of its best gains so far). A running job's
/// cancel flag is written to the store first and its token cancelled after: a refused write leaves
/// the job running as if nobody had asked.
///
/// Durability. With a durable store (JobStore::durable) the manager takes up, when it starts,
/// every job the store holds unfinished: running ones first, each resumed from its last
/// checkpoint (the iterations after it run again and give the same entries, so the result is
/// bit-identical to an uninterrupted run), then queued ones in their order. Its shutdown does not
/// cancel anything: queued jobs stay queued, running ones stop between iterations and stay
/// running with a checkpoint of their last iteration, and the next start continues them.
///
/// Store outages. When a durable store refuses a write in the middle of a job (disk full,
/// read-only, ...), the job stops there and is parked: it stays `running` in the store as it last
/// recorded it, and the manager retries the store with a growing delay (store_retry up to
/// store_retry_max). Once a probe write goes through, the parked jobs are taken up again from their
/// last checkpoints, ahead of the queue, so they finish as if nothing had happened; a restart
/// meanwhile resumes them the same way. A parked job can be cancelled once the store writes.

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "ehatune/core/job.hpp"
#include "ehatune/server/job_store.hpp"
#include "ehatune/server/store_health.hpp"

namespace ehatune::server {

/// Runs one tuning job; ehatune::run_tuning unless a test substitutes it.
using TuningRunner = std::function<TuningOutcome(const JobSpec&, const TuningControl&)>;

struct ManagerOptions {
  std::size_t threads = 0;           ///< TBB threads per job and pool size; 0: all hardware threads
  std::size_t max_running_jobs = 2;  ///< K: jobs running at once
  std::size_t queue_limit = 64;      ///< Q: jobs waiting beyond the K running ones
  TuningRunner runner;               ///< empty: ehatune::run_tuning
  /// After a refused write: the first delay before the store is tried again; it doubles with
  /// every try up to store_retry_max, and starts again once a look finds the store writing.
  std::chrono::milliseconds store_retry{1000};
  std::chrono::milliseconds store_retry_max{60000};
  /// Nice increment of the runner threads (and so of the oneTBB workers they start), so that
  /// the HTTP threads never queue behind simulations; 0: the process's own priority.
  int worker_nice = 0;
  /// SCHED_IDLE for the runner threads (and the oneTBB workers they start, which inherit it):
  /// they run only when a CPU has nothing else to do; worker_nice is then moot.
  bool worker_idle = false;
};

/// Why a submission was refused.
class SubmitRejected : public std::runtime_error {
 public:
  enum class Reason {
    queue_full,            ///< Q jobs already wait
    idempotency_conflict,  ///< the key was used for a different spec
    shutting_down,         ///< the manager no longer accepts jobs
  };
  SubmitRejected(Reason reason, const std::string& message)
      : std::runtime_error(message), reason_(reason) {}
  [[nodiscard]] Reason reason() const { return reason_; }

 private:
  Reason reason_;
};

/// What submit() did.
struct SubmitResult {
  JobSummary job;
  bool created = false;  ///< false: an earlier submission with the same idempotency key
};

/// What cancel() did.
enum class CancelResult {
  not_found,
  cancelled,         ///< was queued: now cancelled
  requested,         ///< is running: it ends cancelled within one iteration
  already_finished,  ///< succeeded or failed: nothing to cancel (a cancelled job reports this too)
};

/// Counters for /metrics.
struct ManagerStats {
  JobCounts jobs;
  std::size_t queue_depth = 0;
  std::size_t running = 0;
  std::uint64_t evaluations_total = 0;  ///< candidate simulations run by all jobs
  std::uint64_t plant_steps_total = 0;  ///< RK4 steps of those, and of each job's final run
  bool accepting = true;
  std::size_t waiting_for_store = 0;  ///< jobs parked by a refused write
  StoreHealth store;
  // Replicas sharing a store (job_leases.hpp); empty and zero otherwise.
  std::string replica_id;
  std::uint64_t lease_renewals = 0;  ///< leases this replica renewed since its start
  std::size_t leases_held = 0;       ///< jobs this replica holds the lease of
};

class JobManager {
 public:
  /// Takes up the unfinished jobs of the store (see Durability), then starts K runner threads.
  /// Throws std::invalid_argument when K is 0, StoreError when the store cannot be read or
  /// written.
  JobManager(ManagerOptions options, std::unique_ptr<JobStore> store);
  /// Shuts down (begin_shutdown) and joins the runners.
  ~JobManager();
  JobManager(const JobManager&) = delete;
  JobManager& operator=(const JobManager&) = delete;

  /// Queues a job for a validated spec. With an idempotency key already used for the same spec
  /// it returns that job (created = false). Throws SubmitRejected.
  SubmitResult submit(const JobSpec& spec, const std::string& idempotency_key = {});

  [[nodiscard]] std::optional<JobSummary> find(const std::string& id) const;
  /// The job's summary, shared with other readers: answered from memory while the job has not
  /// changed since the last read (and at most a second old), else read from the store. Null
  /// for an unknown job.
  [[nodiscard]] std::shared_ptr<const JobSummary> find_shared(const std::string& id) const;
  [[nodiscard]] JobPage list(const JobQuery& query) const;
  /// Entries after iteration `since`, as recorded (see HistoryEntry); nullopt for an unknown job.
  /// A job running here is answered from memory, any other from the store, with the same entries.
  [[nodiscard]] std::optional<std::vector<HistoryEntry>> history(const std::string& id,
                                                                 std::size_t since) const;
  /// history(id, since) appended to `out` as one JSON array (append_history_array), without
  /// copying the entries of a job running here; the iteration of the last entry (`since` when
  /// none), nullopt for an unknown job.
  std::optional<std::size_t> append_history(const std::string& id, std::size_t since,
                                            std::string& out) const;
  /// How many history entries a job running here has recorded (they only grow while it runs);
  /// nullopt for a job not running here.
  [[nodiscard]] std::optional<std::size_t> recorded_entries(const std::string& id) const;
  /// The result document (parsed); nullopt for an unknown job or one without a result.
  [[nodiscard]] std::optional<nlohmann::json> result(const std::string& id) const;
  /// The result document's text as stored, for answers that send it unchanged.
  [[nodiscard]] std::optional<std::string> result_text(const std::string& id) const;

  CancelResult cancel(const std::string& id);

  /// What purge() did.
  enum class PurgeResult { not_found, purged, not_finished };
  /// Deletes a finished job with its history and result (the store never reuses its id).
  PurgeResult purge(const std::string& id);

  /// What the start found in the store.
  struct RecoveryReport {
    std::size_t resumed = 0;    ///< continued from a checkpoint
    std::size_t restarted = 0;  ///< were running, had no checkpoint yet: run from the start
    std::size_t requeued = 0;   ///< were queued
    std::size_t failed = 0;     ///< could not be taken up (their stored spec no longer parses)
  };
  [[nodiscard]] const RecoveryReport& recovery() const;

  /// A counter that grows with every change to any job.
  [[nodiscard]] std::uint64_t version() const;
  /// Waits until version() differs from `seen` (shutdown changes it too) or the timeout passes;
  /// returns the current version.
  std::uint64_t wait_for_change(std::uint64_t seen, std::chrono::milliseconds timeout) const;

  [[nodiscard]] ManagerStats stats() const;
  [[nodiscard]] StoreHealth store_health() const;
  /// True for a job a refused write parked (see Store outages); it is `running` in the store.
  [[nodiscard]] bool waiting_for_store(const std::string& id) const;
  [[nodiscard]] bool accepting() const;
  [[nodiscard]] const ManagerOptions& options() const;

  /// Counts of what shutdown found.
  struct ShutdownReport {
    std::size_t cancelled_queued = 0;
    std::size_t cancelled_running = 0;
    std::size_t kept_queued = 0;        ///< durable store: left queued for the next start
    std::size_t suspended_running = 0;  ///< durable store: stopped, resumed at the next start
    std::size_t kept_parked = 0;        ///< waiting for the store: resumed at the next start
  };
  /// Stops accepting jobs, and with an in-memory store cancels the queued ones and asks the
  /// running ones to stop; with a durable store it keeps the queued ones and stops the running
  /// ones between iterations without cancelling them (see Durability). Returns at once;
  /// idempotent (later calls report zeros).
  ShutdownReport begin_shutdown();
  /// Begins the shutdown (if not begun) and waits for the runner threads to finish, which takes
  /// at most about one iteration of the running jobs.
  void join();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace ehatune::server
