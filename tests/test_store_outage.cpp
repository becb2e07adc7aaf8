// Store outages while the service runs: a durable store that refuses writes (a full disk, a
// read-only remount) in the middle of a job. The health tracking reports it, the job waits
// parked at its last checkpoint instead of hanging or failing, new work gets 503, and once the
// store takes writes again the job goes on by itself and ends bit-identical to an uninterrupted
// run (everything but elapsed_seconds). The store here is real SQLite behind a decorator that
// refuses on demand, as SQLITE_FULL would.

#include <atomic>
#include <condition_variable>
#include <future>
#include <mutex>
#include <string>
#include <thread>

#include "ehatune/server/forwarding_job_store.hpp"
#include "ehatune/server/job_manager.hpp"
#include "ehatune/server/store_health.hpp"
#include "result_test_support.hpp"
#include "server_test_support.hpp"
#include "store_test_support.hpp"

namespace ehatune::test {
namespace {

using server::JobManager;
using server::JobStatus;
using server::StoreError;
using namespace std::chrono_literals;

/// A durable store that refuses every write while `refusing` is set; it starts refusing by
/// itself when asked to record iteration `refuse_at` (0: never).
class RefusingStore final : public server::ForwardingJobStore {
 public:
  explicit RefusingStore(std::unique_ptr<server::JobStore> inner)
      : ForwardingJobStore(std::move(inner)) {}

  std::atomic<bool> refusing{false};
  std::atomic<std::size_t> refuse_at{0};
  std::atomic<std::size_t> refused{0};  ///< writes refused so far

  server::JobSummary insert(const server::NewJob& job) override {
    gate();
    return ForwardingJobStore::insert(job);
  }
  void mark_running(std::string_view id, server::TimePoint t) override {
    gate();
    ForwardingJobStore::mark_running(id, t);
  }
  void mark_cancel_requested(std::string_view id) override {
    gate();
    ForwardingJobStore::mark_cancel_requested(id);
  }
  void record_iteration(std::string_view id, const server::IterationUpdate& u,
                        const SwarmState& swarm) override {
    if (refuse_at != 0 && u.entry.iteration == refuse_at) {
      refuse_at = 0;
      refusing = true;
    }
    gate();
    ForwardingJobStore::record_iteration(id, u, swarm);
  }
  void finish(std::string_view id, const server::JobOutcome& outcome) override {
    gate();
    ForwardingJobStore::finish(id, outcome);
  }
  server::ResumePoint rewind(std::string_view id) override {
    gate();
    return ForwardingJobStore::rewind(id);
  }
  void suspend(std::string_view id, const std::optional<SwarmState>& swarm) override {
    gate();
    ForwardingJobStore::suspend(id, swarm);
  }
  bool purge(std::string_view id) override {
    gate();
    return ForwardingJobStore::purge(id);
  }
  void probe_write() override {
    gate();
    ForwardingJobStore::probe_write();
  }

 private:
  void gate() {
    if (!refusing) return;
    ++refused;
    throw StoreError(StoreError::Kind::full, "database or disk is full (refused by the test)");
  }
};

std::unique_ptr<RefusingStore> refusing_sqlite_store(const TempDir& dir) {
  return std::make_unique<RefusingStore>(
      server::open_sqlite_job_store(sqlite_options(dir.file("jobs.db"))));
}

/// Waits (at most 60 s, on the manager's change counter) until `pred()`.
template <class Pred>
bool eventually(const JobManager& m, Pred pred) {
  const auto deadline = std::chrono::steady_clock::now() + 60s;
  std::uint64_t seen = m.version();
  while (!pred()) {
    if (std::chrono::steady_clock::now() > deadline) return false;
    seen = m.wait_for_change(seen, 10ms);
  }
  return true;
}

/// One runner on two threads; the store is tried again after 5, 10, 20, 20, ... ms.
server::ManagerOptions quick_retries() {
  server::ManagerOptions o;
  o.threads = 2;
  o.max_running_jobs = 1;
  o.store_retry = 5ms;
  o.store_retry_max = 20ms;
  return o;
}

TEST(HealthTrackingStore, ARefusedWriteMarksItUnwritableUntilAWriteGoesThrough) {
  TempDir dir;
  auto inner = refusing_sqlite_store(dir);
  RefusingStore& disk = *inner;
  server::HealthTrackingStore store(std::move(inner));
  EXPECT_TRUE(store.health().writable);
  const std::string id = store.insert(new_job(small_job_spec())).id;

  disk.refusing = true;
  const auto before = std::chrono::system_clock::now();
  EXPECT_THROW(store.mark_running(id, before), StoreError);
  server::StoreHealth h = store.health();
  EXPECT_FALSE(h.writable);
  EXPECT_EQ(h.kind, "full");
  EXPECT_EQ(h.error, "database or disk is full (refused by the test)");
  ASSERT_TRUE(h.since);
  EXPECT_GE(*h.since, before);
  EXPECT_EQ(h.failed_writes, 1u);
  // Reads go through and tell nothing of writes; a second refusal keeps the first `since`.
  EXPECT_TRUE(store.find(id));
  EXPECT_THROW(store.probe_write(), StoreError);
  EXPECT_EQ(store.health().failed_writes, 2u);
  EXPECT_EQ(store.health().since, h.since);

  disk.refusing = false;
  store.probe_write();  // a real committed SQLite write
  h = store.health();
  EXPECT_TRUE(h.writable);
  EXPECT_TRUE(h.kind.empty());
  EXPECT_TRUE(h.error.empty());
  EXPECT_FALSE(h.since);
  EXPECT_EQ(h.failed_writes, 2u);                        // a count since the start
  EXPECT_EQ(store.find(id)->status, JobStatus::queued);  // the probe changed nothing
}

TEST(StoreOutage, AJobARefusedWriteStopsWaitsParkedAndFinishesBitIdentically) {
  TempDir dir;
  const JobSpec spec = small_job_spec(4, 10);
  const json expected = reference_result(spec);
  auto store = refusing_sqlite_store(dir);
  RefusingStore& disk = *store;  // owned by the manager below
  disk.refuse_at = 4;
  JobManager m(quick_retries(), std::move(store));
  const std::string id = m.submit(spec).job.id;

  ASSERT_TRUE(eventually(m, [&] { return m.waiting_for_store(id); }));
  // As the store last recorded it: running, three iterations in, nothing lost.
  const server::JobSummary parked = *m.find(id);
  EXPECT_EQ(parked.status, JobStatus::running);
  EXPECT_EQ(parked.progress.iteration, 3u);
  EXPECT_EQ(m.history(id, 0)->size(), 3u);
  const server::StoreHealth health = m.store_health();
  EXPECT_FALSE(health.writable);
  EXPECT_EQ(health.kind, "full");
  const server::ManagerStats stats = m.stats();
  EXPECT_EQ(stats.waiting_for_store, 1u);
  EXPECT_EQ(stats.running, 0u);  // no runner is held by it
  EXPECT_FALSE(stats.store.writable);
  // Meanwhile new work and the cancellation are refused with the store's error (503 over HTTP).
  EXPECT_THROW((void)m.submit(small_job_spec(2, 2)), StoreError);
  EXPECT_THROW((void)m.cancel(id), StoreError);
  // The watcher keeps trying, and the job keeps waiting.
  const std::size_t refused = disk.refused;
  ASSERT_TRUE(eventually(m, [&] { return disk.refused >= refused + 3; }));
  EXPECT_TRUE(m.waiting_for_store(id));

  disk.refusing = false;
  ASSERT_TRUE(eventually(m, [&] {
    const auto job = m.find(id);
    return job && server::is_finished(job->status);
  }));
  EXPECT_EQ(m.find(id)->status, JobStatus::succeeded);
  EXPECT_FALSE(m.waiting_for_store(id));
  EXPECT_TRUE(m.store_health().writable);
  EXPECT_EQ(m.stats().waiting_for_store, 0u);
  const json result = without_elapsed(*m.result(id));
  EXPECT_EQ(result.at("history").dump(), expected.at("history").dump());
  EXPECT_EQ(result.dump(), expected.dump());
  const auto history = m.history(id, 0);
  ASSERT_EQ(history->size(), 10u);
  for (std::size_t i = 0; i < 10; ++i) {
    EXPECT_EQ((*history)[i].iteration, i + 1);
    EXPECT_EQ((*history)[i].json, expected.at("history")[i].dump());
  }
}

TEST(StoreOutage, ARefusedSubmissionLeavesNothingAndEveryJobEndsOnceTheStoreWrites) {
  TempDir dir;
  const JobSpec first = small_job_spec(4, 4, 0.05, 1);
  const JobSpec second = small_job_spec(4, 4, 0.05, 2);
  auto store = refusing_sqlite_store(dir);
  RefusingStore& disk = *store;
  JobManager m(quick_retries(), std::move(store));
  disk.refusing = true;
  EXPECT_THROW((void)m.submit(first), StoreError);
  EXPECT_EQ(m.list(server::JobQuery{}).jobs.size(), 0u);  // the refused job left no trace
  EXPECT_EQ(m.stats().queue_depth, 0u);
  disk.refusing = false;
  disk.refuse_at = 1;  // the first iteration of the first job is refused
  const std::string a = m.submit(first).job.id;
  EXPECT_EQ(a, "job-1");
  const std::string b = m.submit(second).job.id;
  ASSERT_TRUE(eventually(m, [&] { return m.waiting_for_store(a); }));
  // The second one either waits parked too (its own first write was refused) or in the queue.
  disk.refusing = false;
  ASSERT_TRUE(eventually(m, [&] {
    return server::is_finished(m.find(a)->status) && server::is_finished(m.find(b)->status);
  }));
  EXPECT_EQ(without_elapsed(*m.result(a)).dump(), reference_result(first).dump());
  EXPECT_EQ(without_elapsed(*m.result(b)).dump(), reference_result(second).dump());
  EXPECT_TRUE(m.store_health().writable);
}

TEST(StoreOutage, OverHttpReadyzMetricsAndTheJobTellOfItAndNewJobsGet503) {
  TempDir dir;
  const JobSpec spec = small_job_spec(4, 8);
  auto store = refusing_sqlite_store(dir);
  RefusingStore& disk = *store;
  disk.refuse_at = 2;
  server::ServiceOptions options;
  options.store = std::move(store);
  TestServer server(test_config(), std::move(options));
  auto client = server.client();
  const std::string id = submit(client, wire::to_json(spec));

  const json parked = wait_for_job(
      client, id, [](const json& j) { return j.contains("waiting_for_store") || is_finished(j); });
  ASSERT_TRUE(parked.contains("waiting_for_store")) << parked.dump();
  EXPECT_EQ(parked.at("status"), "running");
  EXPECT_EQ(parked.at("waiting_for_store").at("kind"), "full");
  EXPECT_EQ(parked.at("progress").at("iteration"), 1);

  const auto ready = client.Get("/readyz");
  ASSERT_TRUE(ready);
  EXPECT_EQ(ready->status, 503);
  EXPECT_EQ(json::parse(ready->body).at("error").at("code"), "store_unavailable");
  EXPECT_EQ(client.Get("/healthz")->status, 200);  // the process itself is fine
  const std::string metrics = client.Get("/metrics")->body;
  EXPECT_NE(metrics.find("\nehatune_store_writable 0\n"), std::string::npos) << metrics;
  EXPECT_NE(metrics.find("\nehatune_jobs_waiting_for_store 1\n"), std::string::npos);
  const auto refused = post_json(client, "/v1/jobs", small_spec(2, 2, 0.02).dump());
  ASSERT_TRUE(refused);
  EXPECT_EQ(refused->status, 503);
  EXPECT_EQ(json::parse(refused->body).at("error").at("code"), "store_unavailable");
  EXPECT_FALSE(refused->get_header_value("Retry-After").empty());
  EXPECT_EQ(client.Get(("/v1/jobs/" + id + "/history").c_str())->status, 200);  // reads work

  disk.refusing = false;
  const json done = wait_until_finished(client, id);
  EXPECT_EQ(done.at("status"), "succeeded");
  EXPECT_FALSE(done.contains("waiting_for_store"));
  const json result = without_elapsed(get_json(client, "/v1/jobs/" + id + "/result"));
  const json expected = reference_result(spec);
  EXPECT_EQ(result.at("history").dump(), expected.at("history").dump());
  EXPECT_EQ(result.at("gains").dump(), expected.at("gains").dump());
  EXPECT_EQ(client.Get("/readyz")->status, 200);
  const std::string after = client.Get("/metrics")->body;
  EXPECT_NE(after.find("\nehatune_store_writable 1\n"), std::string::npos) << after;
  EXPECT_NE(after.find("\nehatune_jobs_waiting_for_store 0\n"), std::string::npos);
}

/// A durable store whose first write of one kind after arm() waits until release(): a job's end
/// or a queued job's cancellation (finish), a running job's cancellation (its flag) or a purge,
/// stuck in its write (a slow fsync, a stalled disk). It can also refuse the next cancel flag.
class StuckStore final : public server::ForwardingJobStore {
 public:
  using ForwardingJobStore::ForwardingJobStore;
  enum class Write { finish, cancel_flag, purge };

  std::atomic<bool> refuse_cancel_flag{false};  ///< refuses the next cancel flag, once

  void finish(std::string_view id, const server::JobOutcome& outcome) override {
    hold(Write::finish, id);
    ForwardingJobStore::finish(id, outcome);
  }
  void mark_cancel_requested(std::string_view id) override {
    if (refuse_cancel_flag.exchange(false)) {
      throw StoreError(StoreError::Kind::full, "database or disk is full (refused by the test)");
    }
    hold(Write::cancel_flag, id);
    ForwardingJobStore::mark_cancel_requested(id);
  }
  bool purge(std::string_view id) override {
    hold(Write::purge, id);
    return ForwardingJobStore::purge(id);
  }
  void arm(Write write = Write::finish) {
    const std::lock_guard lock(mutex_);
    armed_ = write;
    stuck_.clear();
  }
  /// The id of the job whose write is stuck (empty if none got stuck within 60 s).
  std::string wait_stuck() {
    std::unique_lock lock(mutex_);
    changed_.wait_for(lock, 60s, [&] { return !stuck_.empty(); });
    return stuck_;
  }
  void release() {
    const std::lock_guard lock(mutex_);
    armed_.reset();
    changed_.notify_all();
  }

 private:
  void hold(Write write, std::string_view id) {
    std::unique_lock lock(mutex_);
    if (armed_ == write && stuck_.empty()) {
      stuck_ = std::string(id);
      changed_.notify_all();
      changed_.wait(lock, [&] { return armed_ != write; });
    }
  }

  std::mutex mutex_;
  std::condition_variable changed_;
  std::optional<Write> armed_;
  std::string stuck_;
};

/// A SQLite store in `dir` behind a StuckStore.
std::unique_ptr<StuckStore> stuck_sqlite_store(const TempDir& dir) {
  return std::make_unique<StuckStore>(
      server::open_sqlite_job_store(sqlite_options(dir.file("jobs.db"))));
}

/// GET `path` answers `status`.
void expect_answer(httplib::Client& client, const std::string& path, int status) {
  const auto r = client.Get(path.c_str());
  ASSERT_TRUE(r) << path;
  EXPECT_EQ(r->status, status) << path << ": " << r->body;
}

/// Releases the store's stuck write on scope exit: a failed check does not leave it stuck.
struct Release {
  StuckStore& disk;
  ~Release() { disk.release(); }
};

TEST(StoreOutage, ReadsSubmissionsAndCancelsAnswerWhileAFinishOrACancelIsStuckInTheStore) {
  TempDir dir;
  auto owned = stuck_sqlite_store(dir);
  StuckStore& disk = *owned;
  server::ServiceOptions options;
  options.store = std::move(owned);
  server::ServerConfig config = test_config();
  config.max_running_jobs = 1;  // a second job waits in the queue
  TestServer server(config, std::move(options));
  const Release release_at_exit{disk};
  auto client = server.client();
  const auto answers = [&](const std::string& path, int status) {
    expect_answer(client, path, status);
  };

  // A job's end stuck in the store: it stays running; reads, /readyz, a submission (which
  // queues behind it) and the cancellation of that queued job all answer meanwhile.
  disk.arm();
  const std::string ending = submit(client, small_spec(2, 2, 0.01));
  ASSERT_EQ(disk.wait_stuck(), ending);
  const std::string queued = submit(client, small_spec(2, 2, 0.01));
  EXPECT_EQ(get_json(client, "/v1/jobs/" + ending).at("status"), "running");
  EXPECT_EQ(get_json(client, "/v1/jobs/" + queued).at("status"), "queued");
  for (const std::string& path : {std::string("/healthz"), std::string("/readyz"),
                                  std::string("/metrics"), "/v1/jobs/" + ending + "/history"}) {
    answers(path, 200);
  }
  const auto cancelled = client.Delete(("/v1/jobs/" + queued).c_str());
  ASSERT_TRUE(cancelled);
  EXPECT_EQ(cancelled->status, 200) << cancelled->body;
  EXPECT_EQ(json::parse(cancelled->body).at("status"), "cancelled");
  EXPECT_EQ(get_json(client, "/v1/jobs/" + ending).at("status"), "running");  // still stuck
  disk.release();
  EXPECT_EQ(wait_until_finished(client, ending).at("status"), "succeeded");
  EXPECT_EQ(get_json(client, "/v1/jobs/" + queued).at("status"), "cancelled");

  // A cancellation of a queued job stuck in the store: the job stays queued (no runner takes
  // it), and reads, /readyz and a submission answer meanwhile.
  const std::string long_job = submit(client, small_spec(2, 10000, 0.01));
  wait_for_job(client, long_job, [](const json& j) { return j.at("status") == "running"; });
  const std::string waiting = submit(client, small_spec(2, 2, 0.01));
  disk.arm();
  auto cancel = std::async(std::launch::async, [&] {
    httplib::Client c = server.client();
    const auto r = c.Delete(("/v1/jobs/" + waiting).c_str());
    return r ? r->status : 0;
  });
  const Release release_cancel{disk};
  ASSERT_EQ(disk.wait_stuck(), waiting);
  EXPECT_EQ(get_json(client, "/v1/jobs/" + waiting).at("status"), "queued");
  answers("/readyz", 200);
  answers("/v1/jobs/" + long_job, 200);
  const std::string later = submit(client, small_spec(2, 2, 0.01));
  EXPECT_EQ(cancel.wait_for(0s), std::future_status::timeout) << "the cancellation did not wait";
  disk.release();
  EXPECT_EQ(cancel.get(), 200);
  EXPECT_EQ(get_json(client, "/v1/jobs/" + waiting).at("status"), "cancelled");
  const auto stop = client.Delete(("/v1/jobs/" + long_job).c_str());
  ASSERT_TRUE(stop);
  EXPECT_EQ(stop->status, 202) << stop->body;
  EXPECT_EQ(wait_until_finished(client, long_job).at("status"), "cancelled");
  EXPECT_EQ(wait_until_finished(client, later).at("status"), "succeeded");
  EXPECT_EQ(get_json(client, "/v1/jobs/" + waiting).at("progress").at("iteration"), 0);
}

TEST(StoreOutage, ReadsListsAndSubmissionsAnswerWhileARunningJobsCancelOrAPurgeIsStuckInTheStore) {
  TempDir dir;
  auto owned = stuck_sqlite_store(dir);
  StuckStore& disk = *owned;
  server::ServiceOptions options;
  options.store = std::move(owned);
  TestServer server(test_config(), std::move(options));  // two runners
  const Release release_at_exit{disk};
  auto client = server.client();
  const auto answers = [&](const std::string& path, int status) {
    expect_answer(client, path, status);
  };
  const auto in_background = [&](const std::string& path) {
    return std::async(std::launch::async, [&server, path] {
      httplib::Client c = server.client();
      const auto r = c.Delete(path.c_str());
      return r ? r->status : 0;
    });
  };

  // A running job's cancellation stuck in writing its flag: the runner is not told before the
  // flag is durable, so the job runs on, and reads, a listing, /readyz and a submission answer.
  const std::string long_job = submit(client, small_spec(2, 10000, 0.01));
  wait_for_job(client, long_job,
               [](const json& j) { return j.at("progress").at("iteration") >= 1; });
  disk.arm(StuckStore::Write::cancel_flag);
  auto cancel = in_background("/v1/jobs/" + long_job);
  const Release release_cancel{disk};
  ASSERT_EQ(disk.wait_stuck(), long_job);
  const json during = get_json(client, "/v1/jobs/" + long_job);
  EXPECT_EQ(during.at("status"), "running");
  wait_for_job(client, long_job, [&](const json& j) {
    return j.at("progress").at("iteration") > during.at("progress").at("iteration");
  });
  for (const std::string& path :
       {std::string("/healthz"), std::string("/readyz"), std::string("/metrics"),
        std::string("/v1/jobs"), "/v1/jobs/" + long_job + "/history",
        "/v1/jobs/" + long_job + "/history?since=1"}) {
    answers(path, 200);
  }
  const std::string later = submit(client, small_spec(2, 2, 0.01));  // the second runner's
  EXPECT_EQ(cancel.wait_for(0s), std::future_status::timeout) << "the cancellation did not wait";
  EXPECT_FALSE(disk.find(long_job)->cancel_requested);
  disk.release();
  EXPECT_EQ(cancel.get(), 202);
  EXPECT_TRUE(disk.find(long_job)->cancel_requested);  // durable before the answer
  EXPECT_EQ(wait_until_finished(client, long_job).at("status"), "cancelled");
  EXPECT_EQ(wait_until_finished(client, later).at("status"), "succeeded");

  // A purge stuck in its delete: the job reads whole meanwhile, and everything else answers.
  disk.arm(StuckStore::Write::purge);
  auto purge = in_background("/v1/jobs/" + long_job + "?purge=true");
  const Release release_purge{disk};
  ASSERT_EQ(disk.wait_stuck(), long_job);
  EXPECT_EQ(get_json(client, "/v1/jobs/" + long_job).at("status"), "cancelled");
  for (const std::string& path :
       {std::string("/readyz"), std::string("/metrics"), std::string("/v1/jobs"),
        "/v1/jobs/" + long_job + "/history", "/v1/jobs/" + later}) {
    answers(path, 200);
  }
  const std::string after = submit(client, small_spec(2, 2, 0.01));
  EXPECT_EQ(purge.wait_for(0s), std::future_status::timeout) << "the purge did not wait";
  disk.release();
  EXPECT_EQ(purge.get(), 200);
  answers("/v1/jobs/" + long_job, 404);
  answers("/v1/jobs/" + long_job + "/history", 404);
  EXPECT_FALSE(disk.find(long_job));
  EXPECT_EQ(wait_until_finished(client, after).at("status"), "succeeded");
}

TEST(StoreOutage, ARefusedCancelFlagLeavesTheJobRunningAndOneStuckWhileItEndsSaysItFinished) {
  TempDir dir;
  auto owned = stuck_sqlite_store(dir);
  StuckStore& disk = *owned;
  JobManager m(quick_retries(), std::move(owned));
  const Release release_at_exit{disk};
  const auto iteration = [&](const std::string& id) { return m.find(id)->progress.iteration; };
  const auto finished = [&](const std::string& id) {
    return [&m, id] { return server::is_finished(m.find(id)->status); };
  };

  // Refused: nothing is cancelled, the job runs on; a later cancellation goes through.
  const std::string id = m.submit(small_job_spec(2, 10000, 0.01)).job.id;
  ASSERT_TRUE(eventually(m, [&] { return iteration(id) >= 1; }));
  disk.refuse_cancel_flag = true;
  EXPECT_THROW((void)m.cancel(id), StoreError);
  const std::size_t at = iteration(id);
  ASSERT_TRUE(eventually(m, [&] { return iteration(id) >= at + 2; }));
  EXPECT_EQ(m.find(id)->status, JobStatus::running);
  EXPECT_FALSE(disk.find(id)->cancel_requested);
  EXPECT_EQ(m.cancel(id), server::CancelResult::requested);
  EXPECT_TRUE(disk.find(id)->cancel_requested);
  ASSERT_TRUE(eventually(m, finished(id)));
  EXPECT_EQ(m.find(id)->status, JobStatus::cancelled);

  // Stuck while the job ends by itself: it was never told, it succeeds, and the cancellation
  // then answers that it had finished.
  const JobSpec spec = small_job_spec(2, 1000, 0.01);
  const std::string short_job = m.submit(spec).job.id;
  ASSERT_TRUE(eventually(m, [&] { return iteration(short_job) >= 1; }));
  disk.arm(StuckStore::Write::cancel_flag);
  auto cancel = std::async(std::launch::async, [&] { return m.cancel(short_job); });
  const Release release_cancel{disk};
  ASSERT_EQ(disk.wait_stuck(), short_job) << "the job ended before its cancellation began";
  ASSERT_TRUE(eventually(m, finished(short_job)));
  EXPECT_EQ(m.find(short_job)->status, JobStatus::succeeded);
  disk.release();
  EXPECT_EQ(cancel.get(), server::CancelResult::already_finished);
  EXPECT_EQ(m.find(short_job)->status, JobStatus::succeeded);
  EXPECT_EQ(m.history(short_job, 0)->size(), 1000u);
}

TEST(StoreOutage, RetryDelaysThatCannotWorkAreRefusedWithTheirValues) {
  server::ManagerOptions o = quick_retries();
  o.store_retry = 0ms;
  EXPECT_THROW(JobManager(o, server::make_memory_job_store()), std::invalid_argument);
  o.store_retry = 50ms;
  o.store_retry_max = 20ms;
  try {
    JobManager m(o, server::make_memory_job_store());
    ADD_FAILURE() << "a maximum below the first delay was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("50 ms and 20 ms"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace ehatune::test
