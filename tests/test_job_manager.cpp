// The job manager alone (no HTTP): queue, K runners, cancellation, idempotency, failures, shutdown,
// and the store seam.

#include "ehatune/server/job_manager.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <thread>

#include "ehatune/server/forwarding_job_store.hpp"
#include "ehatune/wire/job_spec_json.hpp"
#include "ehatune/wire/result_json.hpp"

namespace ehatune::server {
namespace {

using nlohmann::json;
using namespace std::chrono_literals;

JobSpec small(std::size_t particles = 4, std::size_t iterations = 5, double duration = 0.05) {
  return wire::parse_job_spec(
      json{{"simulation", {{"duration", duration}}},
           {"tuner", {{"particles", particles}, {"iterations", iterations}}}});
}

ManagerOptions options(std::size_t k = 2, std::size_t queue = 16, TuningRunner runner = {}) {
  ManagerOptions o;
  o.threads = 2;
  o.max_running_jobs = k;
  o.queue_limit = queue;
  o.runner = std::move(runner);
  return o;
}

/// Polls until `pred(job)` or 60 s.
JobSummary wait_for(const JobManager& m, const std::string& id,
                    const std::function<bool(const JobSummary&)>& pred) {
  const auto deadline = std::chrono::steady_clock::now() + 60s;
  std::uint64_t seen = m.version();
  for (;;) {
    const JobSummary job = *m.find(id);
    if (pred(job)) return job;
    if (std::chrono::steady_clock::now() > deadline) {
      ADD_FAILURE() << id << " stuck in " << to_string(job.status);
      return job;
    }
    seen = m.wait_for_change(seen, 100ms);
  }
}
JobSummary wait_finished(const JobManager& m, const std::string& id) {
  return wait_for(m, id, [](const JobSummary& j) { return is_finished(j.status); });
}

/// A runner that holds each job until opened, then runs it for real.
class Gate {
 public:
  TuningRunner runner() {
    return [this](const JobSpec& spec, const TuningControl& control) {
      {
        std::unique_lock lock(mutex_);
        opened_.wait(lock, [&] { return open_; });
      }
      return run_tuning(spec, control);
    };
  }
  void open() {
    const std::lock_guard lock(mutex_);
    open_ = true;
    opened_.notify_all();
  }

 private:
  std::mutex mutex_;
  std::condition_variable opened_;
  bool open_ = false;
};

TEST(JobManager, RunsAJobToSucceededWithTheResultOfTheCore) {
  const JobSpec spec = small(5, 6);
  JobManager m(options(), make_memory_job_store());
  const SubmitResult s = m.submit(spec);
  EXPECT_TRUE(s.created);
  EXPECT_EQ(s.job.status, JobStatus::queued);
  EXPECT_EQ(s.job.progress.iterations, 6u);

  const JobSummary done = wait_finished(m, s.job.id);
  ASSERT_EQ(done.status, JobStatus::succeeded) << (done.error ? done.error->message : "");
  EXPECT_EQ(done.progress.iteration, 6u);
  EXPECT_EQ(done.progress.evaluations, 30u);
  EXPECT_EQ(done.stop_reason.value_or(""), "iterations");
  ASSERT_TRUE(done.started_at && done.finished_at);
  EXPECT_LE(done.created_at, *done.started_at);
  EXPECT_LE(*done.started_at, *done.finished_at);
  // Its running time up to the last iteration, within that of the whole tuning.
  EXPECT_GT(done.run_seconds, 0.0);
  EXPECT_LE(done.run_seconds, m.result(s.job.id)->at("elapsed_seconds").get<double>());

  // Bit-identical to the core's own run with another thread count, same serialiser.
  TuningControl direct;
  direct.threads = 1;
  const TuningOutcome core = run_tuning(spec, direct);
  json expected = wire::to_json(core, spec);
  expected["spec"] = wire::to_json(spec);
  json got = *m.result(s.job.id);
  expected.erase("elapsed_seconds");
  got.erase("elapsed_seconds");
  EXPECT_EQ(got, expected);

  const auto history = *m.history(s.job.id, 0);
  ASSERT_EQ(history.size(), 6u);
  for (std::size_t i = 0; i < history.size(); ++i) {
    EXPECT_EQ(history[i].iteration, i + 1);
    EXPECT_EQ(history[i].json, got.at("history")[i].dump());
  }
  EXPECT_EQ(m.history(s.job.id, 4)->size(), 2u);
  EXPECT_EQ(done.best->cost, got.at("cost").get<double>());
  EXPECT_EQ(done.best->gains, got.at("gains"));
  const ManagerStats stats = m.stats();
  EXPECT_EQ(stats.jobs.of(JobStatus::succeeded), 1u);
  EXPECT_EQ(stats.evaluations_total, 30u);
  // Every RK4 step the job took: its candidates' (a failed one stops early) and its final run's.
  std::size_t steps = core.best.result.plant_steps;
  for (const IterationReport& r : core.history) steps += r.plant_steps;
  EXPECT_EQ(stats.plant_steps_total, steps);
  EXPECT_LE(stats.plant_steps_total, 31u * 5000u);
  EXPECT_GT(stats.plant_steps_total, 5000u);
}

TEST(JobManager, ProgressOnlyGrowsAndWaitersAreWoken) {
  JobManager m(options(), make_memory_job_store());
  const std::string id = m.submit(small(4, 12)).job.id;
  std::size_t last_iteration = 0;
  std::size_t last_evaluations = 0;
  std::size_t observations = 0;
  std::uint64_t seen = m.version();
  for (;;) {
    const JobSummary j = *m.find(id);
    EXPECT_GE(j.progress.iteration, last_iteration);
    EXPECT_GE(j.progress.evaluations, last_evaluations);
    EXPECT_EQ(m.history(id, 0)->size(), j.progress.iteration);
    last_iteration = j.progress.iteration;
    last_evaluations = j.progress.evaluations;
    ++observations;
    if (is_finished(j.status)) break;
    seen = m.wait_for_change(seen, 1s);
  }
  EXPECT_EQ(last_iteration, 12u);
  EXPECT_GT(observations, 3u);  // woken along the way, not only at the end
}

TEST(JobManager, RunsAtMostKJobsAtOnce) {
  std::atomic<int> active{0};
  std::atomic<int> peak{0};
  const TuningRunner counting = [&](const JobSpec& spec, const TuningControl& control) {
    const int now = ++active;
    int p = peak.load();
    while (now > p && !peak.compare_exchange_weak(p, now)) {
    }
    TuningOutcome out = run_tuning(spec, control);
    std::this_thread::sleep_for(10ms);  // widen the window in which runs overlap
    --active;
    return out;
  };
  JobManager m(options(2, 16, counting), make_memory_job_store());
  std::vector<std::string> ids;
  for (int i = 0; i < 6; ++i) ids.push_back(m.submit(small(4, 3)).job.id);
  for (const std::string& id : ids) EXPECT_EQ(wait_finished(m, id).status, JobStatus::succeeded);
  EXPECT_EQ(peak.load(), 2);
  EXPECT_EQ(m.stats().running, 0u);
}

TEST(JobManager, ABigJobDoesNotStarveASmallOne) {
  // Both jobs get an arena as wide as the pool; the small one still runs to the end while the
  // big one (5000 iterations) keeps going.
  JobManager m(options(2), make_memory_job_store());
  const std::string big = m.submit(small(4, 5000, 0.5)).job.id;
  wait_for(m, big, [](const JobSummary& j) { return j.progress.iteration >= 1; });
  const std::string little = m.submit(small(4, 3, 0.05)).job.id;
  EXPECT_EQ(wait_finished(m, little).status, JobStatus::succeeded);
  EXPECT_EQ(m.find(big)->status, JobStatus::running);
  EXPECT_EQ(m.cancel(big), CancelResult::requested);
  EXPECT_EQ(wait_finished(m, big).status, JobStatus::cancelled);
}

TEST(JobManager, RefusesJobsPastTheQueueLimit) {
  Gate gate;
  JobManager m(options(1, 2, gate.runner()), make_memory_job_store());
  const std::string first = m.submit(small()).job.id;
  wait_for(m, first, [](const JobSummary& j) { return j.status == JobStatus::running; });
  const std::string second = m.submit(small()).job.id;
  const std::string third = m.submit(small()).job.id;
  EXPECT_EQ(m.stats().queue_depth, 2u);
  try {
    (void)m.submit(small());
    ADD_FAILURE() << "a fourth job was accepted";
  } catch (const SubmitRejected& e) {
    EXPECT_EQ(e.reason(), SubmitRejected::Reason::queue_full);
  }
  gate.open();
  for (const auto& id : {first, second, third}) {
    EXPECT_EQ(wait_finished(m, id).status, JobStatus::succeeded);
  }
  EXPECT_EQ(m.stats().jobs.of(JobStatus::succeeded), 3u);
}

TEST(JobManager, AnIdempotencyKeyReturnsTheSameJobForTheSameSpecOnly) {
  JobManager m(options(), make_memory_job_store());
  const SubmitResult a = m.submit(small(), "key-1");
  const SubmitResult again = m.submit(small(), "key-1");
  EXPECT_TRUE(a.created);
  EXPECT_FALSE(again.created);
  EXPECT_EQ(again.job.id, a.job.id);
  try {
    (void)m.submit(small(5), "key-1");
    ADD_FAILURE() << "a different spec reused the key";
  } catch (const SubmitRejected& e) {
    EXPECT_EQ(e.reason(), SubmitRejected::Reason::idempotency_conflict);
  }
  EXPECT_NE(m.submit(small(), "key-2").job.id, a.job.id);
  EXPECT_NE(m.submit(small()).job.id, a.job.id);  // no key: always a new job
}

TEST(JobManager, CancelsQueuedJobsAtOnceAndRunningJobsWithinAnIteration) {
  // K = 1: the first job runs (for real, long), the second waits.
  JobManager m(options(1), make_memory_job_store());
  const std::string running = m.submit(small(4, 1000, 0.1)).job.id;
  const std::string queued = m.submit(small()).job.id;
  wait_for(m, running, [](const JobSummary& j) { return j.progress.iteration >= 2; });

  EXPECT_EQ(m.cancel(queued), CancelResult::cancelled);
  const JobSummary q = *m.find(queued);
  EXPECT_EQ(q.status, JobStatus::cancelled);
  EXPECT_FALSE(q.has_result);

  EXPECT_EQ(m.cancel(running), CancelResult::requested);
  const JobSummary r = wait_finished(m, running);
  EXPECT_EQ(r.status, JobStatus::cancelled);
  EXPECT_TRUE(r.cancel_requested);
  EXPECT_EQ(r.stop_reason.value_or(""), "cancelled");
  EXPECT_GE(r.progress.iteration, 2u);
  EXPECT_LT(r.progress.iteration, 1000u);
  EXPECT_EQ(m.history(running, 0)->size(), r.progress.iteration);  // history kept
  const json result = *m.result(running);  // the best gains so far, simulated again
  EXPECT_EQ(result.at("stop_reason"), "cancelled");
  EXPECT_EQ(result.at("history").size(), r.progress.iteration);

  EXPECT_EQ(m.cancel(running), CancelResult::already_finished);
  EXPECT_EQ(m.cancel("job-999"), CancelResult::not_found);
  // The runner serves the next job.
  EXPECT_EQ(wait_finished(m, m.submit(small()).job.id).status, JobStatus::succeeded);
}

TEST(JobManager, AJobWhoseSimulationsAllFailEndsFailedWithAReason) {
  // Negative proportional gain: every candidate drives the piston into the end stop.
  const JobSpec spec = wire::parse_job_spec(json::parse(R"({
    "controller": {"type": "pid", "gains": {"kp": -1000, "ki": 0, "kd": 0}},
    "simulation": {"duration": 0.4},
    "tuner": {"tune": ["kp"], "bounds": {"kp": [-3000, -1000]}, "particles": 4, "iterations": 3}
  })"));
  JobManager m(options(), make_memory_job_store());
  const JobSummary j = wait_finished(m, m.submit(spec).job.id);
  EXPECT_EQ(j.status, JobStatus::failed);
  ASSERT_TRUE(j.error);
  EXPECT_EQ(j.error->code, "simulation_failed");
  EXPECT_NE(j.error->message.find("stroke_limit"), std::string::npos) << j.error->message;
  EXPECT_TRUE(j.has_result);
  const auto history = m.history(j.id, 0);
  ASSERT_EQ(history->size(), 3u);
  for (const server::HistoryEntry& e : *history) EXPECT_EQ(json::parse(e.json).at("failed"), 4);
}

TEST(JobManager, AJobThatThrowsEndsFailedAndTheRunnerCarriesOn) {
  std::atomic<int> calls{0};
  const TuningRunner flaky = [&](const JobSpec& spec, const TuningControl& control) {
    if (calls++ == 0) throw std::runtime_error("boom");
    return run_tuning(spec, control);
  };
  JobManager m(options(1, 16, flaky), make_memory_job_store());
  const JobSummary bad = wait_finished(m, m.submit(small()).job.id);
  EXPECT_EQ(bad.status, JobStatus::failed);
  ASSERT_TRUE(bad.error);
  EXPECT_EQ(bad.error->code, "job_error");
  EXPECT_EQ(bad.error->message, "boom");
  EXPECT_FALSE(bad.has_result);
  EXPECT_EQ(wait_finished(m, m.submit(small()).job.id).status, JobStatus::succeeded);
}

TEST(JobManager, ShutdownCancelsEverythingAndRefusesNewJobs) {
  JobManager m(options(1), make_memory_job_store());
  const std::string running = m.submit(small(4, 1000, 0.1)).job.id;
  const std::string queued = m.submit(small()).job.id;
  wait_for(m, running, [](const JobSummary& j) { return j.progress.iteration >= 1; });
  const JobManager::ShutdownReport report = m.begin_shutdown();
  EXPECT_EQ(report.cancelled_running, 1u);
  EXPECT_EQ(report.cancelled_queued, 1u);
  EXPECT_FALSE(m.accepting());
  try {
    (void)m.submit(small());
    ADD_FAILURE() << "accepted a job while shutting down";
  } catch (const SubmitRejected& e) {
    EXPECT_EQ(e.reason(), SubmitRejected::Reason::shutting_down);
  }
  m.join();
  const JobSummary r = *m.find(running);
  EXPECT_EQ(r.status, JobStatus::cancelled);
  EXPECT_EQ(m.history(running, 0)->size(), r.progress.iteration);
  EXPECT_EQ(m.find(queued)->status, JobStatus::cancelled);
  EXPECT_EQ(m.begin_shutdown().cancelled_running, 0u);  // idempotent
}

/// Keeps every swarm the manager hands the store: the checkpoint seam.
class CheckpointingStore final : public server::ForwardingJobStore {
 public:
  std::vector<SwarmState> checkpoints;
  std::vector<std::size_t> entry_iterations;

  void record_iteration(std::string_view id, const IterationUpdate& u,
                        const SwarmState& swarm) override {
    checkpoints.push_back(swarm);
    entry_iterations.push_back(u.entry.iteration);
    ForwardingJobStore::record_iteration(id, u, swarm);
  }
};

TEST(JobManager, TheStoreReceivesASwarmCheckpointThatResumesBitIdentically) {
  auto store = std::make_unique<CheckpointingStore>();
  const CheckpointingStore& seen = *store;  // owned by the manager below
  const JobSpec spec = small(4, 6);
  std::vector<SwarmState> checkpoints;
  json history;
  {
    JobManager m(options(), std::move(store));
    const std::string id = m.submit(spec).job.id;
    wait_finished(m, id);
    history = m.result(id)->at("history");
    m.join();
    ASSERT_EQ(seen.checkpoints.size(), 6u);
    for (std::size_t i = 0; i < 6; ++i) {
      EXPECT_EQ(seen.checkpoints[i].iteration, i + 1);
      EXPECT_EQ(seen.entry_iterations[i], i + 1);
    }
    checkpoints = seen.checkpoints;
  }
  // What a persistent store will do after a crash: resume from the last checkpoint it kept.
  TuningControl resume;
  resume.resume = checkpoints[2];
  const TuningOutcome rest = run_tuning(spec, resume);
  const json resumed = wire::to_json(rest, spec).at("history");
  ASSERT_EQ(resumed.size(), 3u);
  for (std::size_t i = 0; i < 3; ++i) EXPECT_EQ(resumed[i], history[i + 3]);
}

TEST(JobStore, ListsNewestFirstWithAStatusFilterAndACursor) {
  auto store = make_memory_job_store();
  for (int i = 0; i < 5; ++i) {
    NewJob job;
    job.name = std::to_string(i);
    job.iterations = 1;
    (void)store->insert(job);
  }
  store->finish("job-2", JobOutcome{});
  store->finish("job-4", JobOutcome{});
  JobQuery q;
  q.limit = 2;
  JobPage page = store->list(q);
  ASSERT_EQ(page.jobs.size(), 2u);
  EXPECT_EQ(page.jobs[0].id, "job-5");
  EXPECT_EQ(page.jobs[1].id, "job-4");
  EXPECT_TRUE(page.more);
  q.before_sequence = page.jobs.back().sequence;
  page = store->list(q);
  EXPECT_EQ(page.jobs[0].id, "job-3");
  EXPECT_EQ(page.jobs[1].id, "job-2");
  EXPECT_TRUE(page.more);
  q.before_sequence = page.jobs.back().sequence;
  page = store->list(q);
  ASSERT_EQ(page.jobs.size(), 1u);
  EXPECT_EQ(page.jobs[0].id, "job-1");
  EXPECT_FALSE(page.more);

  JobQuery succeeded;
  succeeded.status = JobStatus::succeeded;
  page = store->list(succeeded);
  ASSERT_EQ(page.jobs.size(), 2u);
  EXPECT_EQ(page.jobs[0].id, "job-4");
  EXPECT_EQ(page.jobs[1].id, "job-2");
  EXPECT_EQ(store->counts().of(JobStatus::queued), 3u);
  EXPECT_FALSE(store->find("job-9"));
  EXPECT_FALSE(store->find("nonsense"));
}

TEST(JobRecord, IdsRoundTripAndRejectLookalikes) {
  EXPECT_EQ(job_id(42), "job-42");
  EXPECT_EQ(job_sequence("job-42"), 42u);
  for (const char* bad : {"job-", "job-0", "job-01", "job-4x", "JOB-4", "4", "job--4", ""}) {
    EXPECT_FALSE(job_sequence(bad)) << bad;
  }
  for (JobStatus s : kJobStatuses) EXPECT_EQ(job_status_from_string(to_string(s)), s);
  EXPECT_FALSE(job_status_from_string("done"));
}

}  // namespace
}  // namespace ehatune::server
