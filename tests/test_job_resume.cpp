// Resuming jobs, in-process and at exact points. A "crash" is a store that recorded a job's
// first k iterations exactly as the job manager does and was then dropped without the job
// finishing; a new manager on the same database must finish the job with a result and history
// bit-identical to an uninterrupted run (everything but elapsed_seconds), whatever k and the
// checkpoint cadence. Also: a graceful shutdown leaves jobs resumable instead of cancelling
// them, a cancellation asked before the crash is honoured after it, and purging over HTTP.

#include <algorithm>
#include <filesystem>
#include <thread>

#include "ehatune/server/job_manager.hpp"
#include "server_test_support.hpp"
#include "store_test_support.hpp"

namespace ehatune::test {
namespace {

using server::JobManager;
using server::JobStatus;
using namespace std::chrono_literals;

server::ManagerOptions manager_options(std::size_t k = 2) {
  server::ManagerOptions o;
  o.threads = 2;
  o.max_running_jobs = k;
  o.queue_limit = 16;
  return o;
}

server::JobSummary wait_finished(const JobManager& m, const std::string& id) {
  const auto deadline = std::chrono::steady_clock::now() + 60s;
  std::uint64_t seen = m.version();
  for (;;) {
    const server::JobSummary job = *m.find(id);
    if (server::is_finished(job.status)) return job;
    if (std::chrono::steady_clock::now() > deadline) {
      ADD_FAILURE() << id << " stuck in " << to_string(job.status);
      return job;
    }
    seen = m.wait_for_change(seen, 100ms);
  }
}

/// Records the first `k` iterations of `run` for a new job of `spec`, as the manager would, and
/// drops the store without finishing the job (what a kill -9 leaves behind).
std::string crash_after(const server::SqliteStoreOptions& options, const JobSpec& spec,
                        const std::vector<RecordedIteration>& run, std::size_t k,
                        bool cancel_requested = false) {
  auto store = server::open_sqlite_job_store(options);
  const std::string id = store->insert(new_job(spec)).id;
  store->mark_running(id, std::chrono::system_clock::now());
  for (std::size_t i = 0; i < k; ++i) store->record_iteration(id, run[i].update, run[i].swarm);
  if (cancel_requested) store->mark_cancel_requested(id);
  return id;
}

struct CrashPoint {
  std::size_t k;                 ///< iterations recorded before the crash
  std::size_t checkpoint_every;  ///< 0: by time only
  double checkpoint_seconds;
};

class ResumeAfterCrash : public ::testing::TestWithParam<CrashPoint> {};

TEST_P(ResumeAfterCrash, FinishesBitIdenticalToAnUninterruptedRun) {
  const CrashPoint p = GetParam();
  const JobSpec spec = small_job_spec(4, 12, 0.05, 7);
  const auto run = recorded_run(spec);
  ASSERT_EQ(run.size(), 12u);
  const json expected = reference_result(spec);

  TempDir dir;
  auto options = sqlite_options(dir.file("jobs.db"));
  options.checkpoint_every = p.checkpoint_every;
  options.checkpoint_seconds = p.checkpoint_seconds;
  const std::string id = crash_after(options, spec, run, p.k);

  JobManager m(manager_options(), server::open_sqlite_job_store(options));
  const JobManager::RecoveryReport& r = m.recovery();
  EXPECT_EQ(r.resumed + r.restarted, 1u);
  const server::JobSummary done = wait_finished(m, id);
  ASSERT_EQ(done.status, JobStatus::succeeded) << (done.error ? done.error->message : "");
  json got = *m.result(id);
  got.erase("elapsed_seconds");
  EXPECT_EQ(got, expected);
  const auto history = *m.history(id, 0);
  ASSERT_EQ(history.size(), expected.at("history").size());
  for (std::size_t i = 0; i < history.size(); ++i) {
    EXPECT_EQ(history[i].iteration, i + 1);
    EXPECT_EQ(json::parse(history[i].json), expected.at("history")[i]);
  }
  EXPECT_EQ(done.progress.iteration, 12u);
  EXPECT_EQ(done.progress.evaluations, 48u);
  EXPECT_EQ(done.best->cost, expected.at("cost").get<double>());
  // What the manager counted for /metrics is this run's work only.
  EXPECT_LE(m.stats().evaluations_total, 48u);
}

INSTANTIATE_TEST_SUITE_P(
    KillPoints, ResumeAfterCrash,
    ::testing::Values(CrashPoint{0, 1, 0.0},    // started, nothing recorded
                      CrashPoint{1, 1, 0.0},    // after the first iteration
                      CrashPoint{5, 1, 0.0},    // in the middle
                      CrashPoint{11, 1, 0.0},   // one iteration to go
                      CrashPoint{12, 1, 0.0},   // every iteration recorded, not finished
                      CrashPoint{7, 3, 0.0},    // checkpoint at 6, iteration 7 runs again
                      CrashPoint{12, 5, 0.0},   // checkpoint at 10, 11 and 12 run again
                      CrashPoint{5, 0, 3600.0}  // no checkpoint yet: from the start
                      ),
    [](const ::testing::TestParamInfo<CrashPoint>& point) {
      return "after" + std::to_string(point.param.k) + "_every" +
             std::to_string(point.param.checkpoint_every) +
             (point.param.checkpoint_seconds > 0 ? "_by_time" : "");
    });

TEST(ResumeAfterCrash, TheTimeBudgetCountsTheRunningTimeBeforeTheCrash) {
  JobSpec spec = small_job_spec(4, 12, 0.05, 7);
  spec.tuner.pso.max_seconds = 50.0;
  std::vector<RecordedIteration> run = recorded_run(spec);
  // The process that crashed had run for 30 s by iteration 3 and 60 s by iteration 6.
  for (std::size_t i = 0; i < run.size(); ++i)
    run[i].update.elapsed_seconds = 10.0 * static_cast<double>(i + 1);
  TempDir dir;
  const auto options = sqlite_options(dir.file("jobs.db"));
  const std::string spent = crash_after(options, spec, run, 6);
  spec.name = "time left";
  const std::string left = crash_after(options, spec, run, 3);

  JobManager m(manager_options(), server::open_sqlite_job_store(options));
  // 60 s of a 50 s budget: it stops where it was, its best gains simulated once more.
  const server::JobSummary a = wait_finished(m, spent);
  EXPECT_EQ(a.status, JobStatus::succeeded);
  EXPECT_EQ(a.stop_reason, "time_budget");
  EXPECT_EQ(a.progress.iteration, 6u);
  EXPECT_EQ(m.history(spent, 0)->size(), 6u);
  EXPECT_GE(m.result(spent)->at("elapsed_seconds").get<double>(), 60.0);
  // 30 s of it: it goes on (these iterations take far less than the 20 s left) to the end.
  const server::JobSummary b = wait_finished(m, left);
  EXPECT_EQ(b.status, JobStatus::succeeded);
  EXPECT_EQ(b.stop_reason, "iterations");
  EXPECT_EQ(b.progress.iteration, 12u);
  EXPECT_GE(m.result(left)->at("elapsed_seconds").get<double>(), 30.0);
}

TEST(ResumeAfterCrashEdgeCases, AJobStalledAtItsCheckpointStaysStalled) {
  JobSpec spec = small_job_spec(4, 30, 0.05, 3);
  spec.tuner.pso.stall_iterations = 2;
  spec.tuner.pso.stall_tolerance = 0.5;  // only a halving counts as progress
  const auto run = recorded_run(spec);
  const json expected = reference_result(spec);
  ASSERT_EQ(expected.at("stop_reason"), "stalled");
  ASSERT_LT(run.size(), 30u);

  TempDir dir;
  const auto options = sqlite_options(dir.file("jobs.db"));
  const std::string id = crash_after(options, spec, run, run.size());
  JobManager m(manager_options(), server::open_sqlite_job_store(options));
  EXPECT_EQ(m.recovery().resumed, 1u);
  const server::JobSummary done = wait_finished(m, id);
  EXPECT_EQ(done.stop_reason.value_or(""), "stalled");
  json got = *m.result(id);
  got.erase("elapsed_seconds");
  EXPECT_EQ(got, expected);
}

TEST(ResumeAfterCrashEdgeCases, ACancellationAskedBeforeTheCrashEndsTheJobCancelled) {
  const JobSpec spec = small_job_spec(4, 12);
  const auto run = recorded_run(spec);
  TempDir dir;
  const auto options = sqlite_options(dir.file("jobs.db"));
  const std::string id = crash_after(options, spec, run, 4, true);
  JobManager m(manager_options(), server::open_sqlite_job_store(options));
  const server::JobSummary done = wait_finished(m, id);
  EXPECT_EQ(done.status, JobStatus::cancelled);
  EXPECT_EQ(done.progress.iteration, 4u);
  EXPECT_EQ(m.history(id, 0)->size(), 4u);
  EXPECT_EQ(m.result(id)->at("history").size(), 4u);
}

TEST(ResumeAfterCrashEdgeCases, QueuedJobsAreQueuedAgainInOrderAfterTheRunningOnes) {
  const JobSpec spec = small_job_spec(2, 3, 0.02);
  TempDir dir;
  const auto options = sqlite_options(dir.file("jobs.db"));
  {
    auto store = server::open_sqlite_job_store(options);
    for (int i = 0; i < 4; ++i) (void)store->insert(new_job(spec));
    store->mark_running("job-3", std::chrono::system_clock::now());
  }
  JobManager m(manager_options(1), server::open_sqlite_job_store(options));
  EXPECT_EQ(m.recovery().restarted, 1u);
  EXPECT_EQ(m.recovery().requeued, 3u);
  // One runner: the jobs finish in the order they run.
  std::vector<std::pair<server::TimePoint, std::string>> started;
  for (const std::string id : {"job-1", "job-2", "job-3", "job-4"}) {
    const server::JobSummary j = wait_finished(m, id);
    EXPECT_EQ(j.status, JobStatus::succeeded);
    started.emplace_back(*j.finished_at, id);
  }
  std::sort(started.begin(), started.end());
  EXPECT_EQ(started[0].second, "job-3");  // the running one first
  EXPECT_EQ(started[1].second, "job-1");
  EXPECT_EQ(started[2].second, "job-2");
  EXPECT_EQ(started[3].second, "job-4");
}

TEST(ResumeAfterCrashEdgeCases, AJobThatFillsTheDiskStaysResumableAndFinishesLater) {
  const JobSpec spec = small_job_spec(4, 40, 0.05, 9);
  const json expected = reference_result(spec);
  TempDir dir;
  const std::string path = dir.file("jobs.db");
  std::string id;
  { id = server::open_sqlite_job_store(sqlite_options(path))->insert(new_job(spec)).id; }
  std::size_t reached = 0;
  {
    auto capped = sqlite_options(path);
    // Room for a few iterations only (closed, the file is all its 4 KiB pages).
    capped.max_page_count = std::filesystem::file_size(path) / 4096 + 1;
    JobManager m(manager_options(1), server::open_sqlite_job_store(capped));
    const auto deadline = std::chrono::steady_clock::now() + 60s;
    // It runs until an iteration cannot be recorded, then stops without finishing.
    while (!(m.stats().running == 0 && m.find(id)->status == JobStatus::running)) {
      ASSERT_LT(std::chrono::steady_clock::now(), deadline);
      std::this_thread::sleep_for(10ms);
    }
    reached = m.find(id)->progress.iteration;
    EXPECT_LT(reached, 40u);
    EXPECT_FALSE(m.find(id)->error);
  }
  JobManager m(manager_options(1), server::open_sqlite_job_store(sqlite_options(path)));
  EXPECT_EQ(m.recovery().resumed, reached > 0 ? 1u : 0u);
  const server::JobSummary done = wait_finished(m, id);
  ASSERT_EQ(done.status, JobStatus::succeeded);
  json got = *m.result(id);
  got.erase("elapsed_seconds");
  EXPECT_EQ(got, expected);
  std::cout << "  the disk filled after iteration " << reached << " of 40\n";
}

TEST(GracefulShutdownWithADurableStore, KeepsJobsAndTheNextStartFinishesThemIdentically) {
  const JobSpec long_job = small_job_spec(4, 150, 0.05, 11);
  const JobSpec short_job = small_job_spec(2, 3, 0.02);
  const json expected = reference_result(long_job);
  TempDir dir;
  const auto options = sqlite_options(dir.file("jobs.db"));
  std::string id;
  {
    JobManager m(manager_options(1), server::open_sqlite_job_store(options));
    id = m.submit(long_job).job.id;
    (void)m.submit(short_job);
    (void)m.submit(short_job);
    std::uint64_t seen = m.version();
    while (m.find(id)->progress.iteration < 3) seen = m.wait_for_change(seen, 100ms);
    const JobManager::ShutdownReport report = m.begin_shutdown();
    EXPECT_EQ(report.suspended_running, 1u);
    EXPECT_EQ(report.kept_queued, 2u);
    EXPECT_EQ(report.cancelled_running + report.cancelled_queued, 0u);
    m.join();
    const server::JobSummary j = *m.find(id);
    EXPECT_EQ(j.status, JobStatus::running);
    EXPECT_FALSE(j.cancel_requested);
    EXPECT_LT(j.progress.iteration, 150u);
    EXPECT_EQ(m.find("job-2")->status, JobStatus::queued);
  }
  JobManager m(manager_options(1), server::open_sqlite_job_store(options));
  EXPECT_EQ(m.recovery().resumed, 1u);
  EXPECT_EQ(m.recovery().requeued, 2u);
  const server::JobSummary done = wait_finished(m, id);
  ASSERT_EQ(done.status, JobStatus::succeeded);
  json got = *m.result(id);
  got.erase("elapsed_seconds");
  EXPECT_EQ(got, expected);
  EXPECT_EQ(wait_finished(m, "job-2").status, JobStatus::succeeded);
  EXPECT_EQ(wait_finished(m, "job-3").status, JobStatus::succeeded);
}

TEST(GracefulShutdownWithADurableStore, AUserCancelDuringShutdownStillCancels) {
  TempDir dir;
  const auto options = sqlite_options(dir.file("jobs.db"));
  JobManager m(manager_options(1), server::open_sqlite_job_store(options));
  const std::string id = m.submit(small_job_spec(4, 10000, 0.05)).job.id;
  std::uint64_t seen = m.version();
  while (m.find(id)->progress.iteration < 1) seen = m.wait_for_change(seen, 100ms);
  EXPECT_EQ(m.cancel(id), server::CancelResult::requested);
  const JobManager::ShutdownReport report = m.begin_shutdown();
  EXPECT_EQ(report.suspended_running, 0u);
  m.join();
  EXPECT_EQ(m.find(id)->status, JobStatus::cancelled);
}

TEST(GracefulShutdownWithAnInMemoryStore, StillCancels) {
  JobManager m(manager_options(1), server::open_sqlite_job_store(sqlite_options(":memory:")));
  const std::string id = m.submit(small_job_spec(4, 10000, 0.05)).job.id;
  (void)m.submit(small_job_spec());
  std::uint64_t seen = m.version();
  while (m.find(id)->progress.iteration < 1) seen = m.wait_for_change(seen, 100ms);
  const JobManager::ShutdownReport report = m.begin_shutdown();
  EXPECT_EQ(report.cancelled_running, 1u);
  EXPECT_EQ(report.cancelled_queued, 1u);
  m.join();
  EXPECT_EQ(m.find(id)->status, JobStatus::cancelled);
}

TEST(Purge, DeletesAFinishedJobOverHttp) {
  TestServer server;
  auto client = server.client();
  const std::string id = submit(client, small_spec(2, 2, 0.02));
  const std::string running = submit(client, small_spec(4, 10000, 0.05));
  wait_until_finished(client, id);
  EXPECT_EQ(client.Delete(("/v1/jobs/" + id + "?purge=maybe").c_str())->status, 400);
  const auto r = client.Delete(("/v1/jobs/" + id + "?purge=true").c_str());
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200) << r->body;
  EXPECT_EQ(json::parse(r->body), (json{{"id", id}, {"purged", true}}));
  EXPECT_EQ(client.Get(("/v1/jobs/" + id).c_str())->status, 404);
  EXPECT_EQ(client.Get(("/v1/jobs/" + id + "/result").c_str())->status, 404);
  EXPECT_EQ(client.Delete(("/v1/jobs/" + id + "?purge=true").c_str())->status, 404);
  const auto busy = client.Delete(("/v1/jobs/" + running + "?purge=true").c_str());
  EXPECT_EQ(busy->status, 409);
  EXPECT_EQ(json::parse(busy->body).at("error").at("code"), "job_not_finished");
  EXPECT_EQ(client.Delete(("/v1/jobs/" + running + "?purge=false").c_str())->status, 202);
}

}  // namespace
}  // namespace ehatune::test
