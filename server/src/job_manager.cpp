#include "ehatune/server/job_manager.hpp"

#include <oneapi/tbb/global_control.h>
#include <sched.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>
#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <deque>
#include <exception>
#include <map>
#include <mutex>
#include <set>
#include <thread>
#include <unordered_map>
#include <utility>

#include "ehatune/server/job_leases.hpp"
#include "ehatune/wire/identify_json.hpp"
#include "ehatune/wire/job_spec_json.hpp"
#include "ehatune/wire/result_json.hpp"

namespace ehatune::server {

namespace {

struct QueuedJob {
  std::string id;
  JobSpec spec;
  nlohmann::json normalised;
  // A job taken up from a durable store:
  std::optional<SwarmState> resume;   ///< its last checkpoint
  std::vector<HistoryEntry> history;  ///< the stored entries up to the checkpoint
  bool cancel_on_start = false;       ///< its cancellation was asked before the restart
  double elapsed_before = 0.0;        ///< its running time up to the checkpoint
};

TimePoint now() {
  return std::chrono::system_clock::now();
}

std::size_t iteration_budget(const JobSpec& spec) {
  // PSO and identify (a PSO over rig parameters) run iterations; ZN is one step.
  return spec.tuner.method != TuningMethod::ziegler_nichols ? spec.tuner.pso.iterations : 1;
}

JobBest best_of(const SimulationOutcome& o) {
  return JobBest{o.evaluation.cost, std::string(to_string(o.result.status)),
                 wire::gains_to_json(o.controller)};
}

}  // namespace

struct JobManager::Impl {
  ManagerOptions options;
  std::unique_ptr<HealthTrackingStore> store;
  std::unique_ptr<tbb::global_control> pool_limit;

  // Queue, running set, acceptance. Lock order: submit_mutex, transition_mutex, this mutex,
  // then the store's. The transitions a store write makes (a submission's insert, a runner's
  // end-of-job finish or suspend, a cancellation (its finish or its flag), the store watcher's
  // probe and rewinds, an in-memory store's shutdown) are decided under it and written outside
  // it; what they change is published under it afterwards. Purges do not take it at all.
  // Readers never take it: they read `view` (below), the summary cache, a running job's live
  // history or the store's read path (its own connections).
  mutable std::mutex mutex;
  std::mutex submit_mutex;  ///< serialises submissions, across their store insert (see submit)
  std::mutex purge_mutex;   ///< serialises purges, across their store find and delete
  /// Serialises cancellations with each other, with the store watcher's take-up of the parked
  /// jobs and with an in-memory store's shutdown, across their store writes: a parked job is
  /// cancelled or taken up, never both, and a running job's flag is written before it is told.
  std::mutex transition_mutex;
  /// A queued job whose cancellation is being written (under transition_mutex): runners pass
  /// over it, and a shutdown leaves its finish to the cancellation. Under `mutex`.
  std::string cancelling;
  std::condition_variable work_ready;
  std::deque<QueuedJob> queue;
  std::deque<QueuedJob> parked;  ///< interrupted by a refused write (see Store outages)
  std::condition_variable store_retry_wake;
  std::thread store_watcher;
  std::map<std::string, CancelToken> running;
  std::set<std::string> user_cancelled;  ///< running jobs a user (not a shutdown) cancelled
  bool accepting = true;
  bool suspending = false;  ///< a shutdown with a durable store: stopped jobs stay resumable
  RecoveryReport recovery;
  std::vector<std::thread> runners;

  // Replicas sharing the store (job_leases.hpp); null for a store of one service. The queue is
  // then the store's: runners claim jobs from it, and `queue` holds only parked jobs taken up.
  SharedJobStore* shared = nullptr;
  std::unique_ptr<LeaseKeeper> leases;
  std::set<std::string> lost;    ///< running jobs whose lease is gone: stopped, nothing written
  std::uint64_t claim_hint = 0;  ///< grows when a job may be there to claim

  /// What readers ask of the queue (stats, accepting, waiting_for_store), published under
  /// `mutex` after each change and read under its own short lock.
  struct View {
    std::size_t queue_depth = 0;
    std::size_t running = 0;
    bool accepting = true;
    std::set<std::string> parked;
  };
  mutable std::mutex view_mutex;
  View view;

  /// Publishes the queue's state to readers. Under `mutex`.
  void publish() {
    View v{queue.size(), running.size(), accepting, {}};
    for (const QueuedJob& p : parked) v.parked.insert(p.id);
    const std::lock_guard lock(view_mutex);
    view = std::move(v);
  }

  // Change notification for pollers and event streams. `version` grows with every change;
  // `job_versions[id]` with every change to that job, `epoch` with every change whose jobs are
  // not named (then every job may have changed).
  mutable std::mutex change_mutex;
  mutable std::condition_variable changed;
  std::uint64_t version = 0;
  std::uint64_t epoch = 0;
  std::unordered_map<std::string, std::uint64_t> job_versions;

  /// What a cached summary was read at: valid while neither its job nor the epoch changed.
  struct CacheKey {
    std::uint64_t job_version = 0;
    std::uint64_t epoch = 0;
    bool operator==(const CacheKey&) const = default;
  };
  CacheKey cache_key(const std::string& id) const {
    const std::lock_guard lock(change_mutex);
    const auto it = job_versions.find(id);
    return CacheKey{it == job_versions.end() ? 0 : it->second, epoch};
  }

  // Summaries read from the store, per job, for as long as the job does not change: a poll of
  // a job between two of its iterations is answered from memory. Read under the cache's own
  // short lock; a miss reads the store outside it.
  struct CachedSummary {
    CacheKey key;
    std::shared_ptr<const JobSummary> summary;
    std::chrono::steady_clock::time_point read_at;
  };
  /// A cached summary is read again after this long even when no change was announced (the
  /// store's retention sweep deletes jobs without the manager).
  static constexpr std::chrono::seconds kSummaryMaxAge{1};
  static constexpr std::size_t kSummaryCacheSize = 1024;
  mutable std::mutex cache_mutex;
  mutable std::unordered_map<std::string, CachedSummary> summaries;

  std::shared_ptr<const JobSummary> find_shared(const std::string& id) const {
    const CacheKey key = cache_key(id);  // before the read: the read is at least this new
    const auto t = std::chrono::steady_clock::now();
    {
      const std::lock_guard lock(cache_mutex);
      if (const auto it = summaries.find(id); it != summaries.end() && it->second.key == key &&
                                              t - it->second.read_at < kSummaryMaxAge) {
        return it->second.summary;
      }
    }
    std::optional<JobSummary> job = store->find(id);
    if (!job) return nullptr;
    auto summary = std::make_shared<const JobSummary>(std::move(*job));
    const std::lock_guard lock(cache_mutex);
    if (summaries.size() >= kSummaryCacheSize) summaries.clear();
    CachedSummary& slot = summaries[id];
    // A concurrent reader may have stored a newer one meanwhile; either is right for `key`.
    slot = CachedSummary{key, summary, t};
    return summary;
  }

  /// The history of a job running here, as the store has it: seeded with the entries the store
  /// kept (a resumed job's, up to its checkpoint; none for a fresh one) when a runner takes the
  /// job, and each entry appended after the store wrote it, so it is always what the store's
  /// history would return (at most the entry being written behind). Readers copy a range of it
  /// under its own short lock; the runner drops it once the job's end is written and published
  /// (a finished job's status read before its history then finds the store complete), when the
  /// job is parked, or when its lease is lost. At most K of these, each at most the job's
  /// iterations plus polish steps.
  struct LiveHistory {
    mutable std::mutex mutex;
    std::vector<HistoryEntry> entries;  ///< in iteration order

    /// Entries with iteration > since, as the store's history() gives them.
    std::vector<HistoryEntry> after(std::size_t since) const {
      const std::lock_guard lock(mutex);
      const auto first =
          std::partition_point(entries.begin(), entries.end(),
                               [&](const HistoryEntry& e) { return e.iteration <= since; });
      return std::vector<HistoryEntry>(first, entries.end());
    }
    /// after(since) appended to `out` as one JSON array; the last entry's iteration (or since).
    std::size_t append_after(std::size_t since, std::string& out) const {
      const std::lock_guard lock(mutex);
      const auto first =
          std::partition_point(entries.begin(), entries.end(),
                               [&](const HistoryEntry& e) { return e.iteration <= since; });
      append_history_array(std::span(first, entries.end()), out);
      return first == entries.end() ? since : entries.back().iteration;
    }
    void append(HistoryEntry entry) {
      const std::lock_guard lock(mutex);
      entries.push_back(std::move(entry));
    }
    std::size_t size() const {
      const std::lock_guard lock(mutex);
      return entries.size();
    }
  };
  /// The live histories by job id. Taken alone, or inside `mutex` (never the other way round).
  mutable std::mutex live_mutex;
  std::unordered_map<std::string, std::shared_ptr<LiveHistory>> live;

  std::shared_ptr<LiveHistory> start_live(const std::string& id,
                                          const std::vector<HistoryEntry>& kept) {
    auto h = std::make_shared<LiveHistory>();
    h->entries = kept;
    const std::lock_guard lock(live_mutex);
    live[id] = h;
    return h;
  }
  std::shared_ptr<const LiveHistory> live_of(const std::string& id) const {
    const std::lock_guard lock(live_mutex);
    const auto it = live.find(id);
    return it == live.end() ? nullptr : it->second;
  }
  /// Drops the live history of `id`, if it is still `h` (null: whichever it is).
  void end_live(const std::string& id, const std::shared_ptr<LiveHistory>& h = nullptr) {
    const std::lock_guard lock(live_mutex);
    const auto it = live.find(id);
    if (it != live.end() && (!h || it->second == h)) live.erase(it);
  }

  std::mutex join_mutex;  // join() may be called from the destructor and from a signal thread

  std::atomic<std::uint64_t> evaluations_total{0};
  std::atomic<std::uint64_t> plant_steps_total{0};

  /// A change to jobs not named (every cached summary is stale).
  void bump() {
    {
      const std::lock_guard lock(change_mutex);
      ++version;
      ++epoch;
    }
    changed.notify_all();
  }

  /// A change to job `id` (after the store has it).
  void bump(const std::string& id) {
    {
      const std::lock_guard lock(change_mutex);
      ++version;
      ++job_versions[id];
    }
    changed.notify_all();
  }

  void count(std::size_t evaluations, std::size_t plant_steps) {
    evaluations_total += evaluations;
    plant_steps_total += plant_steps;
  }

  void runner_loop() {
    if (options.worker_idle) {
      // The oneTBB workers this thread's jobs start inherit the policy (as they do the nice
      // value): threads are created with the creating thread's scheduling attributes.
      const sched_param none{};
      sched_setscheduler(0, SCHED_IDLE, &none);
    } else if (options.worker_nice > 0) {
      // Below the HTTP threads; the oneTBB workers this thread's jobs start inherit it.
      setpriority(PRIO_PROCESS, static_cast<id_t>(::syscall(SYS_gettid)), options.worker_nice);
    }
    for (;;) {
      QueuedJob job;
      CancelToken token;
      {
        std::unique_lock lock(mutex);
        if (!next_job(lock, job)) return;  // shutting down
        running.emplace(job.id, token);
        publish();
      }
      std::optional<SwarmState> swarm;
      bool store_failed = false;
      const std::shared_ptr<LiveHistory> history = start_live(job.id, job.history);
      JobOutcome outcome = run_job(job, token, *history, swarm, store_failed);
      // The end of the job is decided under the lock and written outside it: the job stays in
      // `running` until the write is done, so a cancellation meanwhile asks a running job (as
      // it would have a moment earlier) and a shutdown meanwhile finds it still running.
      bool suspend = false;
      bool lost_it = false;
      {
        const std::lock_guard lock(mutex);
        suspend = suspending && outcome.status == JobStatus::cancelled &&
                  !user_cancelled.contains(job.id);
        lost_it = lost.contains(job.id);
      }
      // A durable store that refused a write during the job, or its end, keeps the job as
      // it last recorded it (running, resumable from its checkpoint): parked until the store
      // writes again.
      bool park_it = store_failed;
      try {
        if (lost_it) {
          // Its lease is gone (job_leases.hpp): another replica has it; nothing is written.
        } else if (!store_failed && suspend) {
          store->suspend(job.id, swarm);  // stays running; the next start resumes it
        } else if (!store_failed) {
          store->finish(job.id, outcome);
        }
      } catch (const StoreError&) {
        park_it = store->durable();
      } catch (...) {
        // Not the store's refusal (a bug, or a lease lost during the write): the job stays as
        // it last recorded it, and the runner carries on with the next job.
      }
      {
        const std::lock_guard lock(mutex);
        // A lease lost during the write: another replica has the job, it is not parked here.
        if (lost.erase(job.id) > 0) park_it = false;
        if (park_it) park(job);
        running.erase(job.id);
        if (!park_it) user_cancelled.erase(job.id);
        publish();
      }
      if (shared && !park_it) shared->release(job.id);  // a no-op once finished; never throws
      bump(job.id);
      // After the end is written and published: from here on the store answers its history.
      end_live(job.id, history);
    }
  }

  /// Keeps a job a refused write stopped; the store watcher takes it up again. Under `mutex`.
  void park(const QueuedJob& job) {
    QueuedJob p{job.id, job.spec, job.normalised, {}, {}, user_cancelled.contains(job.id)};
    parked.push_back(std::move(p));
  }

  /// Tries the store again while jobs are parked or the last write was refused, with a delay
  /// that doubles every time; takes the parked jobs up once the store writes.
  void store_watcher_loop() {
    std::chrono::milliseconds delay = options.store_retry;
    for (;;) {
      {
        std::unique_lock lock(mutex);
        store_retry_wake.wait_for(lock, delay, [&] { return !accepting; });
        if (!accepting) return;
        if (parked.empty() && store->health().writable) {
          delay = options.store_retry;
          continue;
        }
      }
      try {
        unpark();
      } catch (const std::exception&) {
        // Still refused (StoreError), or a job that cannot be rewound: tried again later.
      }
      // Grows until a look finds nothing to do, so a store that takes the probe but refuses the
      // jobs' own writes costs one iteration per ever longer delay, not a busy loop.
      delay = std::min(delay * 2, options.store_retry_max);
    }
  }

  /// Probes the store, then rewinds each parked job to its last checkpoint and queues it ahead of
  /// the waiting jobs, in the order they were parked. Throws StoreError when the store still
  /// refuses (the jobs not yet taken up stay parked). The store is written outside `mutex`
  /// (under transition_mutex, so no cancellation takes a parked job meanwhile); the jobs
  /// rewound are then queued at once under it. After a shutdown began they stay parked (running
  /// in the store, resumed at the next start).
  void unpark() {
    const std::lock_guard transition(transition_mutex);
    store->probe_write();
    std::vector<std::string> ids;
    {
      const std::lock_guard lock(mutex);
      for (const QueuedJob& p : parked) ids.push_back(p.id);
    }
    std::vector<std::pair<std::string, ResumePoint>> rewound;
    std::vector<std::string> gone;
    std::exception_ptr failure;
    for (const std::string& id : ids) {
      try {
        rewound.emplace_back(id, store->rewind(id));
      } catch (const LeaseLost&) {
        // Another replica took it over while it was parked.
        gone.push_back(id);
        shared->release(id);  // never throws
      } catch (...) {
        failure = std::current_exception();  // the jobs from here on stay parked
        break;
      }
    }
    {
      const std::lock_guard lock(mutex);
      const auto parked_job = [&](const std::string& id) {
        return std::find_if(parked.begin(), parked.end(),
                            [&](const QueuedJob& q) { return q.id == id; });
      };
      for (const std::string& id : gone) {
        if (const auto p = parked_job(id); p != parked.end()) parked.erase(p);
      }
      std::size_t placed = 0;
      for (auto& [id, point] : rewound) {
        const auto p = parked_job(id);
        if (!accepting || p == parked.end()) continue;
        QueuedJob job = std::move(*p);
        parked.erase(p);
        job.resume = std::move(point.swarm);
        job.history = std::move(point.history);
        job.elapsed_before = point.elapsed_seconds;
        queue.insert(queue.begin() + static_cast<std::ptrdiff_t>(placed++), std::move(job));
      }
      publish();
    }
    work_ready.notify_all();
    bump();
    if (failure) std::rethrow_exception(failure);
  }

  /// The first queued job a runner may take: not one whose cancellation is being written.
  /// Under `mutex`.
  std::deque<QueuedJob>::iterator next_queued() {
    return std::find_if(queue.begin(), queue.end(),
                        [&](const QueuedJob& q) { return q.id != cancelling; });
  }

  /// Takes the next job into `job`: from the queue, or with a shared store, claimed from it
  /// (asked without `mutex`: at once, then whenever a job may be there or every claim_poll, which
  /// finds the jobs of a replica whose leases ran out). False when shutting down. Under `lock`.
  bool next_job(std::unique_lock<std::mutex>& lock, QueuedJob& job) {
    if (!shared) {
      work_ready.wait(lock, [&] { return !accepting || next_queued() != queue.end(); });
      const auto next = next_queued();
      if (next == queue.end()) return false;
      job = std::move(*next);
      queue.erase(next);
      return true;
    }
    const auto poll = std::clamp(shared->lease_duration() / 4, std::chrono::milliseconds(100),
                                 std::chrono::milliseconds(1000));
    for (;;) {
      if (!accepting) return false;
      if (const auto next = next_queued(); next != queue.end()) {
        job = std::move(*next);
        queue.erase(next);
        return true;
      }
      const std::uint64_t seen = claim_hint;
      lock.unlock();
      std::optional<QueuedJob> claimed;
      try {
        claimed = claim();
      } catch (const std::exception&) {
        // The store cannot be reached: tried again after the poll period.
      }
      lock.lock();
      if (claimed) {
        if (!accepting) {
          lock.unlock();  // the release writes the shared store
          shared->release(claimed->id);
          return false;
        }
        if (claimed->cancel_on_start) user_cancelled.insert(claimed->id);
        job = std::move(*claimed);
        return true;
      }
      work_ready.wait_for(lock, poll, [&] { return !accepting || claim_hint != seen; });
    }
  }

  /// Claims a job of the shared store, rewound to its checkpoint; nullopt when there is none.
  std::optional<QueuedJob> claim() {
    for (;;) {
      std::optional<ClaimedJob> c = shared->claim();
      if (!c) return std::nullopt;
      try {
        JobSpec spec = wire::parse_job_spec(c->job.spec);
        return QueuedJob{c->job.id,
                         std::move(spec),
                         c->job.spec,
                         std::move(c->resume.swarm),
                         std::move(c->resume.history),
                         c->job.cancel_requested,
                         c->resume.elapsed_seconds};
      } catch (const wire::SpecError& e) {
        JobOutcome out;
        out.status = JobStatus::failed;
        out.error = JobError{"job_error", std::string("cannot run: the stored spec is no longer "
                                                      "valid: ") +
                                              e.what()};
        out.finished_at = now();
        store->finish(c->job.id, out);
      }
    }
  }

  /// With a shared store: hears of other replicas' changes and starts the heartbeat that keeps
  /// this replica's leases (a job whose lease is lost, or cancelled elsewhere, stops here).
  void start_sharing() {
    shared->set_listener([this](StoreEvent e, const std::string& id) {
      if (e == StoreEvent::queued || e == StoreEvent::unknown) {
        {
          const std::lock_guard lock(mutex);
          ++claim_hint;
        }
        work_ready.notify_all();
      } else if (e == StoreEvent::cancel) {
        LeaseRenewal r;
        r.cancel_requested.push_back(id);
        stop_running(r);
      }
      bump();
    });
    leases = std::make_unique<LeaseKeeper>(
        *shared, [this] { store->probe_write(); },
        [this](const LeaseRenewal& r) { stop_running(r); });
  }

  /// Stops the running jobs a renewal found lost (nothing more of them is written) or
  /// cancelled by another replica.
  void stop_running(const LeaseRenewal& r) {
    const std::lock_guard lock(mutex);
    for (const std::string& id : r.lost) {
      if (const auto it = running.find(id); it != running.end()) {
        lost.insert(id);
        it->second.cancel();
        end_live(id);  // another replica may rewind and rerun it: the store answers
      }
    }
    for (const std::string& id : r.cancel_requested) {
      if (const auto it = running.find(id); it != running.end()) {
        user_cancelled.insert(id);
        it->second.cancel();
      }
    }
  }

  /// Runs one job to its outcome (and its final swarm); never throws.
  JobOutcome run_job(const QueuedJob& job, const CancelToken& token, LiveHistory& history,
                     std::optional<SwarmState>& final_swarm, bool& store_failed) {
    JobOutcome out;
    try {
      store->mark_running(job.id, now());
      bump(job.id);
      const JobSpec& spec = job.spec;
      std::size_t counted = job.resume ? job.resume->evaluations : 0;

      TuningControl control;
      control.threads = options.threads;
      control.cancel = token;
      control.resume = job.resume;
      control.elapsed_before = job.elapsed_before;
      const auto run_start = std::chrono::steady_clock::now();
      if (job.cancel_on_start) token.cancel();
      control.on_iteration = [&](const IterationReport& r, const SwarmState& swarm) {
        IterationUpdate u;
        u.entry = make_history_entry(r.iteration, wire::iteration_to_json(spec, r));
        // While polishing, `iterations` is the swarm's own count (its budget unless a stop rule
        // ended it early), so iteration > iterations tells a polishing job (progress.phase).
        u.progress = JobProgress{
            r.iteration, swarm.polish ? swarm.polish->pso_iteration : spec.tuner.pso.iterations,
            r.evaluations};
        u.best = JobBest{r.gbest_cost, std::string(to_string(r.gbest_status)),
                         wire::iteration_gains_to_json(spec, r.gbest_position)};
        u.elapsed_seconds =
            job.elapsed_before +
            std::chrono::duration<double>(std::chrono::steady_clock::now() - run_start).count();
        store->record_iteration(job.id, u, swarm);
        history.append(std::move(u.entry));  // once the store has it
        count(r.evaluations - counted, r.plant_steps);
        counted = r.evaluations;
        bump(job.id);
      };

      const TuningOutcome t =
          options.runner ? options.runner(spec, control) : run_tuning(spec, control);
      final_swarm = t.swarm;
      if (t.ziegler_nichols) {
        count(t.ziegler_nichols->simulations, t.ziegler_nichols->plant_steps);
      } else if (t.evaluations > counted) {
        // Evaluations no iteration report carried (a substituted runner): steps unknown.
        count(t.evaluations - counted, 0);
      }
      count(0, t.best.result.plant_steps);  // the final run of the best gains

      // run_tuning reports the iterations of this run; the result has the whole history. Its spec
      // is the normalised one, exactly what `ehatune tune` prints.
      // The entries before the checkpoint are parsed back here, once per job.
      std::vector<nlohmann::json> earlier;
      if (job.resume) {
        earlier.reserve(job.history.size());
        for (const HistoryEntry& e : job.history) earlier.push_back(nlohmann::json::parse(e.json));
      }
      out.result = wire::to_json(t, spec, earlier);
      out.stop_reason = std::string(to_string(t.stop));
      const std::size_t done = t.swarm ? t.swarm->iteration : (t.ziegler_nichols ? 1 : 0);
      out.progress = JobProgress{done, iteration_budget(spec), t.evaluations};
      out.best = best_of(t.best);
      if (t.stop == StopReason::cancelled) {
        out.status = JobStatus::cancelled;
      } else if (t.best.result.status != SimStatus::ok) {
        out.status = JobStatus::failed;
        out.error = JobError{"simulation_failed", "the simulation of the best gains ended " +
                                                      std::string(to_string(t.best.result.status)) +
                                                      ": " + t.best.result.message};
      } else {
        out.status = JobStatus::succeeded;
      }
    } catch (const StoreError& e) {
      // A durable store keeps the job resumable rather than failing it for the disk's sake.
      store_failed = store->durable();
      out.status = JobStatus::failed;
      out.error = JobError{"store_unavailable", e.what()};
    } catch (const std::exception& e) {
      out.status = JobStatus::failed;
      out.error = JobError{"job_error", e.what()};
    } catch (...) {
      out.status = JobStatus::failed;
      out.error = JobError{"job_error", "unknown error"};
    }
    out.finished_at = now();
    return out;
  }

  /// Takes up the jobs the store holds unfinished: running ones first (resumed from their
  /// checkpoints), then queued ones, each group in submission order.
  void recover() {
    std::vector<JobSummary> jobs = store->unfinished();
    std::stable_partition(jobs.begin(), jobs.end(),
                          [](const JobSummary& j) { return j.status == JobStatus::running; });
    for (const JobSummary& j : jobs) {
      JobSpec spec;
      try {
        spec = wire::parse_job_spec(j.spec);
      } catch (const std::exception& e) {
        JobOutcome out;
        out.status = JobStatus::failed;
        out.error = JobError{"job_error", std::string("cannot resume after a restart: the stored "
                                                      "spec is no longer valid: ") +
                                              e.what()};
        out.finished_at = now();
        store->finish(j.id, out);
        ++recovery.failed;
        continue;
      }
      ResumePoint point = store->rewind(j.id);
      QueuedJob q{j.id,
                  std::move(spec),
                  j.spec,
                  std::move(point.swarm),
                  std::move(point.history),
                  j.cancel_requested,
                  point.elapsed_seconds};
      if (q.resume) {
        ++recovery.resumed;
      } else if (j.status == JobStatus::running) {
        ++recovery.restarted;
      } else {
        ++recovery.requeued;
      }
      if (j.cancel_requested) user_cancelled.insert(j.id);
      queue.push_back(std::move(q));
    }
  }
};

JobManager::JobManager(ManagerOptions options, std::unique_ptr<JobStore> store)
    : impl_(std::make_unique<Impl>()) {
  if (options.max_running_jobs == 0) {
    throw std::invalid_argument("max_running_jobs must be at least 1");
  }
  if (!store) throw std::invalid_argument("the job manager needs a store");
  if (options.store_retry.count() <= 0 || options.store_retry_max < options.store_retry) {
    throw std::invalid_argument("store_retry must be positive and at most store_retry_max (got " +
                                std::to_string(options.store_retry.count()) + " ms and " +
                                std::to_string(options.store_retry_max.count()) + " ms)");
  }
  impl_->options = std::move(options);
  impl_->shared = dynamic_cast<SharedJobStore*>(store.get());  // owned by the tracking store
  impl_->store = std::make_unique<HealthTrackingStore>(std::move(store));
  if (impl_->options.threads > 0) {
    impl_->pool_limit = std::make_unique<tbb::global_control>(
        tbb::global_control::max_allowed_parallelism, impl_->options.threads);
  }
  if (impl_->shared) {
    impl_->start_sharing();  // other replicas run the unfinished jobs too: claimed, not recovered
  } else {
    impl_->recover();
  }
  impl_->publish();
  for (std::size_t k = 0; k < impl_->options.max_running_jobs; ++k) {
    impl_->runners.emplace_back([this] { impl_->runner_loop(); });
  }
  impl_->store_watcher = std::thread([this] { impl_->store_watcher_loop(); });
}

JobManager::~JobManager() {
  begin_shutdown();
  join();
}

SubmitResult JobManager::submit(const JobSpec& spec, const std::string& idempotency_key) {
  nlohmann::json normalised = wire::to_json(spec);
  std::string fingerprint = normalised.dump();
  const auto conflict = [&](const std::string& other) {
    return SubmitRejected(SubmitRejected::Reason::idempotency_conflict,
                          "Idempotency-Key \"" + idempotency_key + "\" was used for " + other +
                              " with a different spec");
  };
  // Submissions are serialised among themselves (idempotency keys, the queue limit) by a lock of
  // their own, held across the store's insert and its fsync; the manager's lock is taken only
  // around the queue, so runners and cancellations never wait for a submission's disk write.
  const std::lock_guard submitting(impl_->submit_mutex);
  if (!idempotency_key.empty()) {
    if (auto existing = impl_->store->find_by_idempotency_key(idempotency_key)) {
      if (existing->fingerprint != fingerprint) throw conflict(existing->id);
      return SubmitResult{std::move(*existing), false};
    }
  }
  const std::size_t shared_queued = impl_->shared ? impl_->shared->queued_count() : 0;
  {
    const std::lock_guard lock(impl_->mutex);
    if (!impl_->accepting) {
      throw SubmitRejected(SubmitRejected::Reason::shutting_down,
                           "the service is shutting down and accepts no new jobs");
    }
    if ((impl_->shared ? shared_queued : impl_->queue.size()) >= impl_->options.queue_limit) {
      throw SubmitRejected(SubmitRejected::Reason::queue_full,
                           "the queue is full (" + std::to_string(impl_->options.queue_limit) +
                               " jobs waiting); retry later");
    }
  }
  SubmitResult out;
  NewJob job{spec.name, normalised, iteration_budget(spec), idempotency_key, fingerprint, now()};
  try {
    out.job = impl_->store->insert(job);
  } catch (const IdempotencyKeyTaken& e) {  // another replica stored the key a moment ago
    if (e.existing().fingerprint != fingerprint) throw conflict(e.existing().id);
    return SubmitResult{e.existing(), false};
  }
  out.created = true;
  bool shut_down = false;
  {
    const std::lock_guard lock(impl_->mutex);
    if (impl_->shared) {
      ++impl_->claim_hint;  // the runners claim it from the store
    } else if (impl_->accepting) {
      impl_->queue.push_back(QueuedJob{out.job.id, spec, std::move(normalised), {}, {}, false});
    } else {
      // The shutdown began during the insert: a durable store keeps the job queued for the
      // next start; an in-memory one cancels it, as the shutdown did the other queued jobs.
      shut_down = !impl_->store->durable();
    }
    impl_->publish();
  }
  if (shut_down) {
    JobOutcome cancelled;
    cancelled.status = JobStatus::cancelled;
    cancelled.stop_reason = std::string(to_string(StopReason::cancelled));
    cancelled.finished_at = now();
    impl_->store->finish(out.job.id, cancelled);
    impl_->bump(out.job.id);
    throw SubmitRejected(SubmitRejected::Reason::shutting_down,
                         "the service is shutting down and accepts no new jobs");
  }
  impl_->work_ready.notify_one();
  impl_->bump(out.job.id);
  return out;
}

std::optional<JobSummary> JobManager::find(const std::string& id) const {
  const std::shared_ptr<const JobSummary> job = impl_->find_shared(id);
  if (!job) return std::nullopt;
  return *job;
}

std::shared_ptr<const JobSummary> JobManager::find_shared(const std::string& id) const {
  return impl_->find_shared(id);
}

JobPage JobManager::list(const JobQuery& query) const {
  return impl_->store->list(query);
}

std::optional<std::vector<HistoryEntry>> JobManager::history(const std::string& id,
                                                             std::size_t since) const {
  // A job running here: from memory, exactly what the store has (see LiveHistory); any other
  // (queued, parked, finished, running on another replica): from the store's read path.
  if (const auto live = impl_->live_of(id)) return live->after(since);
  return impl_->store->history(id, since);
}

std::optional<std::size_t> JobManager::recorded_entries(const std::string& id) const {
  if (const auto live = impl_->live_of(id)) return live->size();
  return std::nullopt;
}

std::optional<std::size_t> JobManager::append_history(const std::string& id, std::size_t since,
                                                      std::string& out) const {
  if (const auto live = impl_->live_of(id)) return live->append_after(since, out);
  const auto entries = impl_->store->history(id, since);
  if (!entries) return std::nullopt;
  append_history_array(*entries, out);
  return entries->empty() ? since : entries->back().iteration;
}

std::optional<nlohmann::json> JobManager::result(const std::string& id) const {
  const std::optional<std::string> text = impl_->store->result(id);
  if (!text) return std::nullopt;
  return nlohmann::json::parse(*text);
}

std::optional<std::string> JobManager::result_text(const std::string& id) const {
  return impl_->store->result(id);
}

CancelResult JobManager::cancel(const std::string& id) {
  // Every cancellation is written outside the manager's lock: the job is found under it (a
  // queued one is marked `cancelling`, which runners pass over), written, then changed under it.
  // transition_mutex keeps other cancellations and the store watcher's take-up off it meanwhile.
  const std::lock_guard transition(impl_->transition_mutex);
  enum class Found { elsewhere, queued, parked, running };
  Found found = Found::elsewhere;
  {
    const std::lock_guard lock(impl_->mutex);
    const auto is_it = [&](const QueuedJob& q) { return q.id == id; };
    if (std::find_if(impl_->queue.begin(), impl_->queue.end(), is_it) != impl_->queue.end()) {
      found = Found::queued;
      impl_->cancelling = id;
    } else if (std::find_if(impl_->parked.begin(), impl_->parked.end(), is_it) !=
               impl_->parked.end()) {
      found = Found::parked;
    } else if (impl_->running.contains(id)) {
      found = Found::running;
    }
  }
  CancelResult result = CancelResult::not_found;
  if (found == Found::queued || found == Found::parked) {
    JobOutcome out;
    out.status = JobStatus::cancelled;
    out.stop_reason = std::string(to_string(StopReason::cancelled));
    out.finished_at = now();
    try {
      // First: a store that cannot write leaves the job queued (or parked); a parked job's
      // store still refusing throws StoreError.
      impl_->store->finish(id, out);
    } catch (...) {
      {
        const std::lock_guard lock(impl_->mutex);
        impl_->cancelling.clear();
      }
      impl_->work_ready.notify_all();
      throw;
    }
    {
      const std::lock_guard lock(impl_->mutex);
      const auto is_it = [&](const QueuedJob& q) { return q.id == id; };
      if (found == Found::queued) {
        impl_->cancelling.clear();
        const auto q = std::find_if(impl_->queue.begin(), impl_->queue.end(), is_it);
        if (q != impl_->queue.end()) impl_->queue.erase(q);  // gone if a shutdown cleared it
      } else {
        const auto p = std::find_if(impl_->parked.begin(), impl_->parked.end(), is_it);
        if (p != impl_->parked.end()) impl_->parked.erase(p);
        impl_->user_cancelled.erase(id);
      }
      impl_->publish();
    }
    result = CancelResult::cancelled;
  } else if (found == Found::running) {
    // The flag first, durable before the runner is told: a store that cannot write throws here
    // and the job runs on as if nobody had asked (nothing half-cancelled).
    impl_->store->mark_cancel_requested(id);
    bool here = false;
    {
      const std::lock_guard lock(impl_->mutex);
      const auto is_it = [&](const QueuedJob& q) { return q.id == id; };
      if (const auto it = impl_->running.find(id); it != impl_->running.end()) {
        // Still running (perhaps already ending: its end then says how it ended, and a
        // shutdown's suspension keeps the flag for the next start).
        impl_->user_cancelled.insert(id);
        it->second.cancel();
        here = true;
      } else if (const auto p = std::find_if(impl_->parked.begin(), impl_->parked.end(), is_it);
                 p != impl_->parked.end()) {
        // A refused write parked it meanwhile: it ends cancelled once taken up again.
        p->cancel_on_start = true;
        impl_->user_cancelled.insert(id);
        here = true;
      }
    }
    if (here) {
      result = CancelResult::requested;
    } else if (const auto job = impl_->store->find(id); !job) {
      result = CancelResult::not_found;  // it ended and was purged meanwhile
    } else {
      // It ended on its own meanwhile, or (a lease lost) another replica runs it, which the
      // durable flag stops.
      result = is_finished(job->status) ? CancelResult::already_finished : CancelResult::requested;
    }
  } else if (impl_->shared) {
    // Queued in the shared store, or running on another replica.
    switch (impl_->shared->request_cancel(id)) {
      case RemoteCancel::not_found:
        result = CancelResult::not_found;
        break;
      case RemoteCancel::cancelled:
        result = CancelResult::cancelled;
        break;
      case RemoteCancel::requested:
        result = CancelResult::requested;
        break;
      case RemoteCancel::already_finished:
        result = CancelResult::already_finished;
        break;
    }
  } else if (impl_->store->find(id)) {
    result = CancelResult::already_finished;
  }
  if (result == CancelResult::cancelled || result == CancelResult::requested) impl_->bump(id);
  return result;
}

JobManager::PurgeResult JobManager::purge(const std::string& id) {
  // Without the manager's lock: a finished job never becomes unfinished, and nothing but a purge
  // or the store's retention sweep deletes one. Purges are serialised among themselves; a reader
  // of the same job meanwhile gets it whole or not at all (the store deletes in one
  // transaction), and the bump after the delete retires its cached summary.
  const std::lock_guard purging(impl_->purge_mutex);
  const std::optional<JobSummary> job = impl_->store->find(id);
  if (!job) return PurgeResult::not_found;
  if (!is_finished(job->status)) return PurgeResult::not_finished;
  if (!impl_->store->purge(id)) {
    // The retention sweep deleted it meanwhile.
    return impl_->store->find(id) ? PurgeResult::not_finished : PurgeResult::not_found;
  }
  impl_->end_live(id);  // its runner may not have dropped it yet
  impl_->bump(id);
  return PurgeResult::purged;
}

const JobManager::RecoveryReport& JobManager::recovery() const {
  return impl_->recovery;
}

std::uint64_t JobManager::version() const {
  const std::lock_guard lock(impl_->change_mutex);
  return impl_->version;
}

std::uint64_t JobManager::wait_for_change(std::uint64_t seen,
                                          std::chrono::milliseconds timeout) const {
  std::unique_lock lock(impl_->change_mutex);
  impl_->changed.wait_for(lock, timeout, [&] { return impl_->version != seen; });
  return impl_->version;
}

ManagerStats JobManager::stats() const {
  ManagerStats s;
  {
    const std::lock_guard lock(impl_->view_mutex);
    s.queue_depth = impl_->view.queue_depth;
    s.running = impl_->view.running;
    s.accepting = impl_->view.accepting;
    s.waiting_for_store = impl_->view.parked.size();
  }
  s.store = impl_->store->health();
  s.jobs = impl_->store->counts();
  s.evaluations_total = impl_->evaluations_total.load();
  s.plant_steps_total = impl_->plant_steps_total.load();
  if (impl_->shared) {
    s.replica_id = impl_->shared->replica_id();
    s.lease_renewals = impl_->shared->lease_renewals();
    s.leases_held = impl_->shared->leases_held();
  }
  return s;
}

StoreHealth JobManager::store_health() const {
  return impl_->store->health();
}

bool JobManager::waiting_for_store(const std::string& id) const {
  const std::lock_guard lock(impl_->view_mutex);
  return impl_->view.parked.contains(id);
}

bool JobManager::accepting() const {
  const std::lock_guard lock(impl_->view_mutex);
  return impl_->view.accepting;
}

const ManagerOptions& JobManager::options() const {
  return impl_->options;
}

JobManager::ShutdownReport JobManager::begin_shutdown() {
  ShutdownReport report;
  // An in-memory store's shutdown writes the queued jobs cancelled and the running ones'
  // cancel flags, after the lock (the jobs are out of the queue by then); transition_mutex keeps
  // a cancellation from finding a queued job neither queued nor yet cancelled meanwhile. A
  // durable store's shutdown writes nothing.
  std::unique_lock<std::mutex> transition;
  if (!impl_->store->durable()) transition = std::unique_lock(impl_->transition_mutex);
  std::vector<std::string> cancel_queued;
  std::vector<std::string> cancel_running;
  {
    const std::lock_guard lock(impl_->mutex);
    if (!impl_->accepting) return report;
    impl_->accepting = false;
    impl_->publish();  // refused from here on, before the store writes below
    if (impl_->store->durable()) {
      // Nothing is cancelled: the next start takes the jobs up where they are.
      report.kept_queued = impl_->queue.size();
      impl_->queue.clear();
      impl_->suspending = true;
      for (auto& [id, token] : impl_->running) {
        token.cancel();
        if (!impl_->user_cancelled.contains(id)) ++report.suspended_running;
      }
      report.kept_parked = impl_->parked.size();  // running in the store: resumed at the next start
    } else {
      for (const QueuedJob& q : impl_->queue) {
        if (q.id == impl_->cancelling) continue;  // its cancellation writes it
        cancel_queued.push_back(q.id);
      }
      report.cancelled_queued = cancel_queued.size();
      impl_->queue.clear();
      for (auto& [id, token] : impl_->running) {
        token.cancel();
        cancel_running.push_back(id);
      }
      report.cancelled_running = cancel_running.size();
    }
    impl_->publish();
  }
  for (const std::string& id : cancel_queued) {
    JobOutcome out;
    out.status = JobStatus::cancelled;
    out.stop_reason = std::string(to_string(StopReason::cancelled));
    out.finished_at = now();
    impl_->store->finish(id, out);
  }
  for (const std::string& id : cancel_running) {
    try {
      impl_->store->mark_cancel_requested(id);
    } catch (const std::exception&) {
      // It ended meanwhile and was purged: nothing left to flag; its token stops it anyway.
    }
  }
  impl_->work_ready.notify_all();
  impl_->store_retry_wake.notify_all();
  impl_->bump();
  return report;
}

void JobManager::join() {
  begin_shutdown();  // a no-op when already begun
  const std::lock_guard lock(impl_->join_mutex);
  for (std::thread& t : impl_->runners) {
    if (t.joinable()) t.join();
  }
  if (impl_->store_watcher.joinable()) impl_->store_watcher.join();
  if (impl_->leases) impl_->leases->stop();  // after the runners' last (fenced) writes
  if (impl_->shared) impl_->shared->set_listener({});
}

}  // namespace ehatune::server
