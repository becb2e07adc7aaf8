// The job store contract, for both durable stores alike (SQLite on a file, PostgreSQL 15 started
// by the test): ids, listing, exact round trips, checkpoints, rewind, suspend, purge, reopening.
// Then what only the shared PostgreSQL store does: migrations that several replicas run at once,
// refusing another schema, the claim order with SKIP LOCKED, leases that fence writes by their
// generation, renewals, remote cancellation, idempotency across replicas, notifications, and
// passwords kept out of messages.

#include <gtest/gtest.h>

#include <future>
#include <thread>

#include "ehatune/server/postgres_job_store.hpp"
#include "postgres_test_support.hpp"
#include "store_test_support.hpp"

namespace ehatune::test {
namespace {

using server::JobOutcome;
using server::JobQuery;
using server::JobStatus;
using server::JobStore;
using server::StoreError;
using namespace std::chrono_literals;

struct Cadence {
  std::size_t every = 1;
  double seconds = 0.0;
};

struct SqliteKind {
  TempDir dir;
  std::unique_ptr<JobStore> open(Cadence c = {}) {
    auto o = sqlite_options(dir.file("jobs.db"));
    o.checkpoint_every = c.every;
    o.checkpoint_seconds = c.seconds;
    return server::open_sqlite_job_store(o);
  }
};

server::PostgresStoreOptions postgres_options(const std::string& uri, const std::string& replica,
                                              std::chrono::milliseconds lease = 15s) {
  server::PostgresStoreOptions o;
  o.uri = uri;
  o.replica_id = replica;
  o.lease = lease;
  o.connections = 2;
  return o;
}

struct PostgresKind {
  std::string uri = shared_postgres().create_database();
  std::unique_ptr<JobStore> open(Cadence c = {}) {
    auto o = postgres_options(uri, "conformance");
    o.checkpoint_every = c.every;
    o.checkpoint_seconds = c.seconds;
    return server::open_postgres_job_store(o);
  }
};

template <class Kind>
class DurableStoreContract : public ::testing::Test {
 protected:
  Kind kind;
};
using DurableKinds = ::testing::Types<SqliteKind, PostgresKind>;
TYPED_TEST_SUITE(DurableStoreContract, DurableKinds);

TYPED_TEST(DurableStoreContract, InsertGivesSequentialIdsAndFindReturnsWhatWasStored) {
  auto store = this->kind.open();
  EXPECT_TRUE(store->durable());
  const JobSpec spec = small_job_spec();
  server::NewJob job = new_job(spec, "key-1");
  job.name = "rig 3 \xc3\xa9";
  const server::JobSummary a = store->insert(job);
  const server::JobSummary b = store->insert(new_job(spec));
  EXPECT_EQ(a.id, "job-1");
  EXPECT_EQ(b.id, "job-2");
  const auto found = store->find("job-1");
  ASSERT_TRUE(found);
  EXPECT_EQ(found->name, "rig 3 \xc3\xa9");
  EXPECT_EQ(found->status, JobStatus::queued);
  EXPECT_EQ(found->spec, job.spec);
  EXPECT_EQ(found->progress.iterations, 6u);
  EXPECT_EQ(found->created_at, job.created_at);  // to the nanosecond
  EXPECT_EQ(found->idempotency_key, "key-1");
  EXPECT_EQ(found->fingerprint, job.fingerprint);
  EXPECT_FALSE(found->started_at || found->finished_at || found->best || found->error);
  EXPECT_FALSE(found->has_result);
  EXPECT_FALSE(store->find("job-3"));
  EXPECT_FALSE(store->find("nonsense"));
  EXPECT_EQ(store->find_by_idempotency_key("key-1")->id, "job-1");
  EXPECT_FALSE(store->find_by_idempotency_key("key-2"));
}

TYPED_TEST(DurableStoreContract, ListsNewestFirstByStatusAndCursorAndCounts) {
  auto store = this->kind.open();
  for (int i = 0; i < 5; ++i) (void)store->insert(new_job(small_job_spec()));
  store->mark_running("job-2", std::chrono::system_clock::now());
  store->mark_running("job-4", std::chrono::system_clock::now());
  JobQuery q;
  q.limit = 2;
  server::JobPage page = store->list(q);
  ASSERT_EQ(page.jobs.size(), 2u);
  EXPECT_EQ(page.jobs[0].id, "job-5");
  EXPECT_EQ(page.jobs[1].id, "job-4");
  EXPECT_TRUE(page.more);
  q.before_sequence = 2;
  page = store->list(q);
  ASSERT_EQ(page.jobs.size(), 1u);
  EXPECT_EQ(page.jobs[0].id, "job-1");
  EXPECT_FALSE(page.more);
  q = JobQuery{};
  q.status = JobStatus::running;
  page = store->list(q);
  ASSERT_EQ(page.jobs.size(), 2u);
  EXPECT_EQ(page.jobs[0].id, "job-4");
  const server::JobCounts c = store->counts();
  EXPECT_EQ(c.of(JobStatus::queued), 3u);
  EXPECT_EQ(c.of(JobStatus::running), 2u);
}

TYPED_TEST(DurableStoreContract, RecordsIterationsAndAnOutcomeExactly) {
  auto store = this->kind.open();
  const JobSpec spec = small_job_spec();
  const auto run = recorded_run(spec);
  const std::string id = store->insert(new_job(spec)).id;
  const auto t0 = std::chrono::system_clock::now();
  store->mark_running(id, t0);
  store->mark_running(id, t0 + 5s);  // a resumed job keeps its first start
  for (const auto& r : run) store->record_iteration(id, r.update, r.swarm);
  auto job = *store->find(id);
  EXPECT_EQ(job.status, JobStatus::running);
  EXPECT_EQ(*job.started_at, t0);
  EXPECT_EQ(job.progress.iteration, 6u);
  EXPECT_EQ(job.progress.evaluations, 24u);
  ASSERT_TRUE(job.best);
  EXPECT_EQ(job.best->cost, run.back().update.best.cost);  // bit for bit
  EXPECT_EQ(job.best->gains, run.back().update.best.gains);
  const auto history = *store->history(id, 0);
  ASSERT_EQ(history.size(), 6u);
  for (std::size_t i = 0; i < 6; ++i) EXPECT_EQ(history[i], run[i].update.entry);
  EXPECT_EQ(store->history(id, 4)->size(), 2u);
  EXPECT_EQ(store->history(id, 6)->size(), 0u);
  EXPECT_FALSE(store->history("job-99", 0));
  store->mark_cancel_requested(id);
  EXPECT_TRUE(store->find(id)->cancel_requested);
  JobOutcome out;
  out.status = JobStatus::failed;
  out.error = server::JobError{"simulation_failed", "diverged at t = 0.1"};
  out.stop_reason = "iterations";
  out.result = reference_result(spec);
  out.progress = server::JobProgress{6, 6, 24};
  out.best = run.back().update.best;
  out.finished_at = t0 + 1234567ns;
  store->finish(id, out);
  job = *store->find(id);
  EXPECT_EQ(job.status, JobStatus::failed);
  EXPECT_EQ(job.error->code, "simulation_failed");
  EXPECT_EQ(job.error->message, "diverged at t = 0.1");
  EXPECT_EQ(job.stop_reason, "iterations");
  EXPECT_EQ(*job.finished_at, t0 + 1234567ns);
  EXPECT_TRUE(job.has_result);
  EXPECT_EQ(json::parse(*store->result(id)), *out.result);  // every double exact
  EXPECT_TRUE(store->unfinished().empty());
}

TYPED_TEST(DurableStoreContract, ANotANumberCostAndAnUnfinishedOrderSurvive) {
  auto store = this->kind.open();
  for (int i = 0; i < 4; ++i) (void)store->insert(new_job(small_job_spec()));
  store->mark_running("job-3", std::chrono::system_clock::now());
  JobOutcome done;
  done.status = JobStatus::cancelled;
  done.best = server::JobBest{std::nan(""), "diverged", json{{"kp", 1.0}}};
  done.finished_at = std::chrono::system_clock::now();
  store->finish("job-2", done);
  EXPECT_TRUE(std::isnan(store->find("job-2")->best->cost));
  std::vector<std::string> ids;
  for (const auto& j : store->unfinished()) ids.push_back(j.id);
  EXPECT_EQ(ids, (std::vector<std::string>{"job-1", "job-3", "job-4"}));
}

TYPED_TEST(DurableStoreContract, PurgeDeletesOnlyFinishedJobsAndNeverReusesAnId) {
  auto store = this->kind.open();
  (void)store->insert(new_job(small_job_spec(), "k1"));
  (void)store->insert(new_job(small_job_spec(), "k2"));
  (void)store->insert(new_job(small_job_spec()));
  const auto now = std::chrono::system_clock::now();
  JobOutcome done;
  done.status = JobStatus::succeeded;
  done.result = json{{"cost", 1.5}};
  done.finished_at = now;
  store->finish("job-2", done);
  done.finished_at = now - 48h;
  store->finish("job-3", done);
  EXPECT_EQ(store->purge_finished_before(now - 24h), 1u);
  EXPECT_FALSE(store->find("job-3"));
  EXPECT_FALSE(store->purge("job-1"));  // queued
  EXPECT_TRUE(store->purge("job-2"));
  EXPECT_FALSE(store->purge("job-2"));
  EXPECT_FALSE(store->result("job-2"));
  EXPECT_FALSE(store->find_by_idempotency_key("k2"));
  EXPECT_EQ(store->insert(new_job(small_job_spec())).id, "job-4");
}

TYPED_TEST(DurableStoreContract, AReopenedStoreHoldsEverythingUnchanged) {
  const JobSpec spec = small_job_spec();
  const auto run = recorded_run(spec);
  const json result = reference_result(spec);
  std::vector<server::JobSummary> before;
  std::vector<std::vector<server::HistoryEntry>> histories;
  {
    auto store = this->kind.open();
    for (int i = 0; i < 3; ++i) (void)store->insert(new_job(spec, "key-" + std::to_string(i)));
    store->mark_running("job-1", std::chrono::system_clock::now());
    for (const auto& r : run) store->record_iteration("job-1", r.update, r.swarm);
    JobOutcome out;
    out.status = JobStatus::succeeded;
    out.stop_reason = "iterations";
    out.result = result;
    out.progress = server::JobProgress{6, 6, 24};
    out.best = run.back().update.best;
    out.finished_at = std::chrono::system_clock::now();
    store->finish("job-1", out);
    store->mark_running("job-2", std::chrono::system_clock::now());
    store->record_iteration("job-2", run[0].update, run[0].swarm);
    for (const std::string id : {"job-1", "job-2", "job-3"}) {
      before.push_back(*store->find(id));
      histories.push_back(*store->history(id, 0));
    }
  }
  auto store = this->kind.open();
  for (std::size_t i = 0; i < 3; ++i) {
    const server::JobSummary after = *store->find(before[i].id);
    EXPECT_EQ(after.status, before[i].status);
    EXPECT_EQ(after.spec, before[i].spec);
    EXPECT_EQ(after.created_at, before[i].created_at);
    EXPECT_EQ(after.started_at, before[i].started_at);
    EXPECT_EQ(after.finished_at, before[i].finished_at);
    EXPECT_EQ(after.progress.evaluations, before[i].progress.evaluations);
    EXPECT_EQ(after.best.has_value(), before[i].best.has_value());
    if (after.best) {
      EXPECT_EQ(after.best->cost, before[i].best->cost);
    }
    EXPECT_EQ(*store->history(before[i].id, 0), histories[i]);
  }
  EXPECT_EQ(json::parse(*store->result("job-1")), result);
  EXPECT_EQ(store->insert(new_job(spec)).id, "job-4");
}

TYPED_TEST(DurableStoreContract, RewindReturnsTheLastCheckpointAndDropsTheHistoryAfterIt) {
  const JobSpec spec = small_job_spec(4, 10);
  const auto run = recorded_run(spec);
  auto store = this->kind.open(Cadence{3, 0.0});  // after iterations 3, 6, 9
  const std::string id = store->insert(new_job(spec)).id;
  store->mark_running(id, std::chrono::system_clock::now());
  const server::ResumePoint fresh = store->rewind(id);  // no checkpoint yet: afresh
  EXPECT_FALSE(fresh.swarm);
  store->mark_running(id, std::chrono::system_clock::now());
  for (std::size_t i = 0; i < 8; ++i) store->record_iteration(id, run[i].update, run[i].swarm);
  const server::ResumePoint p = store->rewind(id);
  ASSERT_TRUE(p.swarm);
  EXPECT_EQ(p.swarm->iteration, 6u);
  EXPECT_EQ(wire::to_json(*p.swarm), wire::to_json(run[5].swarm));  // exact
  ASSERT_EQ(p.history.size(), 6u);
  for (std::size_t i = 0; i < 6; ++i) EXPECT_EQ(p.history[i], run[i].update.entry);
  const auto job = *store->find(id);
  EXPECT_EQ(job.status, JobStatus::queued);
  EXPECT_EQ(job.progress.iteration, 6u);
  EXPECT_EQ(job.best->cost, run[5].update.best.cost);
  EXPECT_EQ(store->history(id, 0)->size(), 6u);
  store->mark_running(id, std::chrono::system_clock::now());
  for (std::size_t i = 6; i < 10; ++i) store->record_iteration(id, run[i].update, run[i].swarm);
  std::vector<server::HistoryEntry> all;
  for (const auto& r : run) all.push_back(r.update.entry);
  EXPECT_EQ(*store->history(id, 0), all);
  EXPECT_EQ(store->rewind(id).swarm->iteration, 9u);
  JobOutcome out;
  out.status = JobStatus::cancelled;
  out.finished_at = std::chrono::system_clock::now();
  store->finish(id, out);
  EXPECT_FALSE(store->rewind(id).swarm);  // a finished job keeps no checkpoint
}

TYPED_TEST(DurableStoreContract, CheckpointsByTimeSuspendAndTheRunningTime) {
  const JobSpec spec = small_job_spec(4, 10);
  auto run = recorded_run(spec);
  for (std::size_t i = 0; i < run.size(); ++i) {
    run[i].update.elapsed_seconds = 1.5 * static_cast<double>(i + 1);
  }
  auto store = this->kind.open(Cadence{0, 0.05});
  const std::string id = store->insert(new_job(spec)).id;
  store->mark_running(id, std::chrono::system_clock::now());
  store->record_iteration(id, run[0].update, run[0].swarm);  // too soon: no checkpoint
  std::this_thread::sleep_for(60ms);
  store->record_iteration(id, run[1].update, run[1].swarm);  // due
  store->record_iteration(id, run[2].update, run[2].swarm);
  EXPECT_EQ(store->find(id)->run_seconds, 4.5);
  store->suspend(id, run[2].swarm);  // a graceful stop after iteration 3
  EXPECT_EQ(store->find(id)->status, JobStatus::running);
  server::ResumePoint p = store->rewind(id);
  ASSERT_TRUE(p.swarm);
  EXPECT_EQ(p.swarm->iteration, 3u);
  EXPECT_EQ(p.history.size(), 3u);
  EXPECT_EQ(p.elapsed_seconds, 4.5);
  store->mark_running(id, std::chrono::system_clock::now());
  store->suspend(id, run[0].swarm);  // not the last recorded iteration: ignored
  EXPECT_EQ(store->rewind(id).swarm->iteration, 3u);
}

// ---------------------------------------------------------------------------------------------
// PostgreSQL only.

std::unique_ptr<server::SharedJobStore> replica(const std::string& uri, const std::string& name,
                                                std::chrono::milliseconds lease = 15s) {
  return server::open_postgres_job_store(postgres_options(uri, name, lease));
}

TEST(PostgresJobStore, ReplicasStartingAtOnceMigrateOnce) {
  const std::string uri = shared_postgres().create_database();
  std::vector<std::future<std::unique_ptr<server::SharedJobStore>>> starts;
  for (int i = 0; i < 4; ++i) {
    starts.push_back(std::async(std::launch::async, [&, i] {
      return replica(uri, std::string("r").append(std::to_string(i)));
    }));
  }
  std::vector<std::unique_ptr<server::SharedJobStore>> stores;
  for (auto& s : starts) stores.push_back(s.get());
  const auto versions = sql(uri, "SELECT version FROM ehatune_schema_migrations");
  ASSERT_EQ(versions.rows(), 1);
  EXPECT_EQ(versions.integer(0, 0), server::postgres_schema_version());
  EXPECT_EQ(sql(uri, "SELECT count(*) FROM replicas").integer(0, 0), 4);
  // Every replica sees the others' jobs.
  (void)stores[0]->insert(new_job(small_job_spec()));
  EXPECT_TRUE(stores[3]->find("job-1"));
}

TEST(PostgresJobStore, RefusesANewerSchemaAndAnotherApplicationsTablesUntouched) {
  const std::string newer = shared_postgres().create_database();
  (void)replica(newer, "a");
  (void)sql(newer, "INSERT INTO ehatune_schema_migrations (version, description) VALUES (99, 'x')");
  try {
    (void)replica(newer, "b");
    ADD_FAILURE() << "a newer schema was opened";
  } catch (const StoreError& e) {
    EXPECT_EQ(e.kind(), StoreError::Kind::incompatible);
    EXPECT_NE(std::string(e.what()).find("schema 99"), std::string::npos) << e.what();
  }
  const std::string foreign = shared_postgres().create_database();
  (void)sql(foreign, "CREATE TABLE jobs (x int)");
  try {
    (void)replica(foreign, "c");
    ADD_FAILURE() << "another application's database was opened";
  } catch (const StoreError& e) {
    EXPECT_EQ(e.kind(), StoreError::Kind::incompatible);
  }
  EXPECT_EQ(sql(foreign, "SELECT to_regclass('history') IS NULL").boolean(0, 0), true);
}

TEST(PostgresJobStore, ClaimsOrphansFirstThenTheQueueInOrderEachJobOnce) {
  const std::string uri = shared_postgres().create_database();
  auto a = replica(uri, "a", 400ms);
  auto b = replica(uri, "b", 400ms);
  for (int i = 0; i < 4; ++i) (void)a->insert(new_job(small_job_spec()));
  EXPECT_EQ(a->queued_count(), 4u);
  const auto a1 = a->claim();
  const auto b1 = b->claim();
  ASSERT_TRUE(a1 && b1);
  EXPECT_EQ(a1->job.id, "job-1");
  EXPECT_EQ(b1->job.id, "job-2");  // job-1 is leased
  a->mark_running("job-1", std::chrono::system_clock::now());
  EXPECT_EQ(a->leases_held(), 1u);
  // Many claims at once: each job goes to one of them.
  std::vector<std::future<std::optional<server::ClaimedJob>>> claims;
  for (int i = 0; i < 4; ++i) {
    claims.push_back(std::async(std::launch::async, [&, i] { return (i % 2 ? a : b)->claim(); }));
  }
  std::vector<std::string> got;
  for (auto& c : claims) {
    if (auto j = c.get()) got.push_back(j->job.id);
  }
  std::sort(got.begin(), got.end());
  EXPECT_EQ(got, (std::vector<std::string>{"job-3", "job-4"}));
  // a stops renewing job-1 (as if killed): once its lease runs out, job-1 is claimed before
  // anything queued later.
  (void)a->insert(new_job(small_job_spec()));
  std::this_thread::sleep_for(500ms);
  (void)b->renew_leases();  // b's leases ran out too
  const auto orphan = b->claim();
  ASSERT_TRUE(orphan);
  EXPECT_TRUE(orphan->job.id == "job-1" || orphan->job.id == "job-2") << orphan->job.id;
  EXPECT_GT(orphan->generation, 1u);
}

TEST(PostgresJobStore, AWriteWithALostLeaseChangesNothing) {
  const std::string uri = shared_postgres().create_database();
  const JobSpec spec = small_job_spec(4, 10);
  const auto run = recorded_run(spec);
  auto a = replica(uri, "a", 400ms);
  auto b = replica(uri, "b", 400ms);
  (void)a->insert(new_job(spec));
  ASSERT_TRUE(a->claim());
  a->mark_running("job-1", std::chrono::system_clock::now());
  for (std::size_t i = 0; i < 4; ++i) a->record_iteration("job-1", run[i].update, run[i].swarm);
  std::this_thread::sleep_for(450ms);  // a is paused past its lease
  EXPECT_EQ(a->overdue_leases(), (std::vector<std::string>{"job-1"}));
  const auto taken = b->claim();
  ASSERT_TRUE(taken);
  ASSERT_TRUE(taken->resume.swarm);
  EXPECT_EQ(taken->resume.swarm->iteration, 4u);
  EXPECT_EQ(taken->resume.history.size(), 4u);
  b->mark_running("job-1", std::chrono::system_clock::now());
  // a wakes up and writes iteration 5: fenced out.
  EXPECT_THROW(a->record_iteration("job-1", run[4].update, run[4].swarm), server::LeaseLost);
  EXPECT_EQ(a->leases_held(), 0u);
  JobOutcome out;
  out.status = JobStatus::succeeded;
  out.finished_at = std::chrono::system_clock::now();
  EXPECT_THROW(a->finish("job-1", out), server::LeaseLost);
  EXPECT_EQ(b->find("job-1")->status, JobStatus::running);
  EXPECT_EQ(b->history("job-1", 0)->size(), 4u);
  // b goes on where the checkpoint left it, and its writes go through.
  for (std::size_t i = 4; i < 10; ++i) b->record_iteration("job-1", run[i].update, run[i].swarm);
  b->finish("job-1", out);
  EXPECT_EQ(b->find("job-1")->status, JobStatus::succeeded);
  EXPECT_EQ(b->history("job-1", 0)->size(), 10u);
}

TEST(PostgresJobStore, RenewalsKeepALeaseAndCarryCancelRequests) {
  const std::string uri = shared_postgres().create_database();
  auto a = replica(uri, "a", 400ms);
  auto b = replica(uri, "b", 400ms);
  (void)a->insert(new_job(small_job_spec()));
  (void)a->insert(new_job(small_job_spec()));
  ASSERT_TRUE(a->claim());
  for (int i = 0; i < 6; ++i) {
    std::this_thread::sleep_for(130ms);
    const server::LeaseRenewal r = a->renew_leases();
    EXPECT_TRUE(r.lost.empty());
  }
  EXPECT_GE(a->lease_renewals(), 6u);
  EXPECT_TRUE(a->overdue_leases().empty());
  const auto next = b->claim();  // 780 ms after the claim: job-1 is still a's
  ASSERT_TRUE(next);
  EXPECT_EQ(next->job.id, "job-2");
  EXPECT_EQ(b->request_cancel("job-1"), server::RemoteCancel::requested);
  const server::LeaseRenewal r = a->renew_leases();
  EXPECT_EQ(r.cancel_requested, (std::vector<std::string>{"job-1"}));
  // A queued job nobody holds ends at once; a finished one is reported so.
  (void)a->insert(new_job(small_job_spec()));
  EXPECT_EQ(a->request_cancel("job-3"), server::RemoteCancel::cancelled);
  EXPECT_EQ(a->find("job-3")->status, JobStatus::cancelled);
  EXPECT_EQ(a->request_cancel("job-3"), server::RemoteCancel::already_finished);
  EXPECT_EQ(a->request_cancel("job-9"), server::RemoteCancel::not_found);
  // Releasing gives the job back at once.
  a->release("job-1");
  EXPECT_EQ(a->leases_held(), 0u);
  const auto again = b->claim();
  ASSERT_TRUE(again);
  EXPECT_EQ(again->job.id, "job-1");
  EXPECT_TRUE(again->job.cancel_requested);
}

TEST(PostgresJobStore, AnIdempotencyKeyIsGlobal) {
  const std::string uri = shared_postgres().create_database();
  auto a = replica(uri, "a");
  auto b = replica(uri, "b");
  const server::JobSummary first = a->insert(new_job(small_job_spec(), "same"));
  try {
    (void)b->insert(new_job(small_job_spec(4, 7), "same"));
    ADD_FAILURE() << "a second job with the same key was stored";
  } catch (const server::IdempotencyKeyTaken& e) {
    EXPECT_EQ(e.existing().id, first.id);
    EXPECT_EQ(e.existing().fingerprint, first.fingerprint);
  }
  EXPECT_EQ(b->counts().of(JobStatus::queued), 1u);
}

TEST(PostgresJobStore, OtherReplicasHearOfChanges) {
  const std::string uri = shared_postgres().create_database();
  auto a = replica(uri, "a");
  auto b = replica(uri, "b");
  std::mutex m;
  std::condition_variable cv;
  std::vector<std::pair<server::StoreEvent, std::string>> heard;
  a->set_listener([&](server::StoreEvent e, const std::string& id) {
    const std::lock_guard lock(m);
    heard.emplace_back(e, id);
    cv.notify_all();
  });
  std::this_thread::sleep_for(100ms);  // listening
  (void)b->insert(new_job(small_job_spec()));
  std::unique_lock lock(m);
  EXPECT_TRUE(cv.wait_for(lock, 5s, [&] {
    return std::any_of(heard.begin(), heard.end(), [](const auto& h) {
      return h.first == server::StoreEvent::queued && h.second == "job-1";
    });
  }));
}

TEST(PostgresJobStore, APasswordNeverAppearsInAMessage) {
  EXPECT_EQ(server::redact_postgres_uri("postgresql://u:s3cret@h:5432/db"),
            "postgresql://u@h:5432/db");
  EXPECT_EQ(server::redact_postgres_uri("postgresql://u@h/db"), "postgresql://u@h/db");
  auto o = postgres_options(
      "postgresql://ehatune:s3cret@127.0.0.1:" + std::to_string(free_loopback_port()) + "/x", "a");
  o.password = "an0ther";
  try {
    (void)server::open_postgres_job_store(o);
    ADD_FAILURE() << "connected to nothing";
  } catch (const StoreError& e) {
    EXPECT_EQ(e.kind(), StoreError::Kind::unavailable);
    const std::string what = e.what();
    EXPECT_EQ(what.find("s3cret"), std::string::npos) << what;
    EXPECT_EQ(what.find("an0ther"), std::string::npos) << what;
    EXPECT_NE(what.find("cannot connect"), std::string::npos) << what;
  }
  o.uri = "mysql://x";
  EXPECT_THROW(server::validate(o), std::invalid_argument);
}

}  // namespace
}  // namespace ehatune::test
