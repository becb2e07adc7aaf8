// The job stores. A typed suite runs the JobStore contract against every implementation (in
// memory, SQLite in memory, SQLite on a file); then what only the SQLite store does: round trips
// through a reopened file, checkpoints and their cadence, rewind and suspend, the schema and its
// migrations, transactions, and refusing a read-only, corrupt, full, foreign, newer or busy
// database with a clear error while leaving its data intact.

#include <sqlite3.h>
#include <sys/wait.h>

#include <thread>

#include "ehatune/server/service.hpp"
#include "server_test_support.hpp"
#include "sqlite_schema.hpp"
#include "store_test_support.hpp"

namespace ehatune::test {
namespace {

using server::JobOutcome;
using server::JobQuery;
using server::JobStatus;
using server::JobStore;
using server::StoreError;
using namespace std::chrono_literals;

// ---------------------------------------------------------------------------------------------
// The contract, for every store.

struct MemoryStore {
  std::unique_ptr<JobStore> open() { return server::make_memory_job_store(); }
};
struct SqliteInMemory {
  std::unique_ptr<JobStore> open() {
    return server::open_sqlite_job_store(sqlite_options(":memory:"));
  }
};
struct SqliteFile {
  TempDir dir;
  std::unique_ptr<JobStore> open() {
    return server::open_sqlite_job_store(sqlite_options(dir.file("jobs.db")));
  }
};

template <class Factory>
class JobStoreContract : public ::testing::Test {
 protected:
  Factory factory;
};
using StoreKinds = ::testing::Types<MemoryStore, SqliteInMemory, SqliteFile>;
TYPED_TEST_SUITE(JobStoreContract, StoreKinds);

TYPED_TEST(JobStoreContract, InsertGivesSequentialIdsAndFindReturnsWhatWasStored) {
  auto store = this->factory.open();
  const JobSpec spec = small_job_spec();
  server::NewJob job = new_job(spec, "key-1");
  job.name = "rig 3 \xc3\xa9";  // UTF-8 survives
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
  EXPECT_EQ(found->progress.iteration, 0u);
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

TYPED_TEST(JobStoreContract, ListsNewestFirstByStatusAndCursorAndCounts) {
  auto store = this->factory.open();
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
  q.before_sequence = 4;
  page = store->list(q);
  EXPECT_EQ(page.jobs[0].id, "job-3");
  q.before_sequence = 2;
  page = store->list(q);
  ASSERT_EQ(page.jobs.size(), 1u);
  EXPECT_FALSE(page.more);
  q = JobQuery{};
  q.status = JobStatus::running;
  page = store->list(q);
  ASSERT_EQ(page.jobs.size(), 2u);
  EXPECT_EQ(page.jobs[0].id, "job-4");
  const server::JobCounts c = store->counts();
  EXPECT_EQ(c.of(JobStatus::queued), 3u);
  EXPECT_EQ(c.of(JobStatus::running), 2u);
  EXPECT_EQ(c.of(JobStatus::succeeded), 0u);
}

TYPED_TEST(JobStoreContract, RecordsIterationsAndAnOutcomeExactly) {
  auto store = this->factory.open();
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

TYPED_TEST(JobStoreContract, UnfinishedAreQueuedAndRunningInSequenceOrder) {
  auto store = this->factory.open();
  for (int i = 0; i < 4; ++i) (void)store->insert(new_job(small_job_spec()));
  store->mark_running("job-3", std::chrono::system_clock::now());
  JobOutcome done;
  done.status = JobStatus::cancelled;
  done.finished_at = std::chrono::system_clock::now();
  store->finish("job-2", done);
  std::vector<std::string> ids;
  for (const auto& j : store->unfinished()) ids.push_back(j.id);
  EXPECT_EQ(ids, (std::vector<std::string>{"job-1", "job-3", "job-4"}));
}

TYPED_TEST(JobStoreContract, PurgeDeletesOnlyFinishedJobsAndNeverReusesAnId) {
  auto store = this->factory.open();
  (void)store->insert(new_job(small_job_spec(), "k1"));
  (void)store->insert(new_job(small_job_spec(), "k2"));
  JobOutcome done;
  done.status = JobStatus::succeeded;
  done.result = json{{"cost", 1.5}};
  done.finished_at = std::chrono::system_clock::now();
  store->finish("job-2", done);
  EXPECT_FALSE(store->purge("job-1"));  // queued
  EXPECT_TRUE(store->purge("job-2"));
  EXPECT_FALSE(store->purge("job-2"));
  EXPECT_FALSE(store->find("job-2"));
  EXPECT_FALSE(store->result("job-2"));
  EXPECT_FALSE(store->find_by_idempotency_key("k2"));
  EXPECT_EQ(store->insert(new_job(small_job_spec())).id, "job-3");
  EXPECT_EQ(store->counts().of(JobStatus::succeeded), 0u);
}

TYPED_TEST(JobStoreContract, PurgeFinishedBeforeACutoff) {
  auto store = this->factory.open();
  const auto now = std::chrono::system_clock::now();
  for (int i = 0; i < 3; ++i) (void)store->insert(new_job(small_job_spec()));
  JobOutcome old;
  old.status = JobStatus::succeeded;
  old.finished_at = now - 48h;
  store->finish("job-1", old);
  JobOutcome recent = old;
  recent.finished_at = now - 1h;
  store->finish("job-2", recent);
  EXPECT_EQ(store->purge_finished_before(now - 24h), 1u);
  EXPECT_FALSE(store->find("job-1"));
  EXPECT_TRUE(store->find("job-2"));
  EXPECT_TRUE(store->find("job-3"));  // queued: never purged
}

TYPED_TEST(JobStoreContract, RewindWithoutACheckpointStartsAfresh) {
  auto store = this->factory.open();
  const JobSpec spec = small_job_spec();
  const auto run = recorded_run(spec);
  const std::string id = store->insert(new_job(spec)).id;
  store->mark_running(id, std::chrono::system_clock::now());
  // The memory store keeps no checkpoints; SQLite has none before the first iteration.
  if constexpr (std::is_same_v<TypeParam, MemoryStore>) {
    for (const auto& r : run) store->record_iteration(id, r.update, r.swarm);
  }
  const server::ResumePoint p = store->rewind(id);
  EXPECT_FALSE(p.swarm);
  EXPECT_TRUE(p.history.empty());
  const auto job = *store->find(id);
  EXPECT_EQ(job.status, JobStatus::queued);
  EXPECT_EQ(job.progress.iteration, 0u);
  EXPECT_FALSE(job.best);
  EXPECT_TRUE(store->history(id, 0)->empty());
}

// ---------------------------------------------------------------------------------------------
// SQLite: checkpoints, rewind, suspend, reopening.

TEST(SqliteJobStore, AReopenedFileHoldsEverythingUnchanged) {
  TempDir dir;
  const std::string path = dir.file("jobs.db");
  const JobSpec spec = small_job_spec();
  const auto run = recorded_run(spec);
  std::vector<server::JobSummary> before;
  std::vector<std::vector<server::HistoryEntry>> histories;
  json result = reference_result(spec);
  {
    auto store = server::open_sqlite_job_store(sqlite_options(path));
    EXPECT_TRUE(store->durable());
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
  auto store = server::open_sqlite_job_store(sqlite_options(path));
  for (std::size_t i = 0; i < 3; ++i) {
    const server::JobSummary after = *store->find(before[i].id);
    EXPECT_EQ(after.status, before[i].status);
    EXPECT_EQ(after.spec, before[i].spec);
    EXPECT_EQ(after.created_at, before[i].created_at);
    EXPECT_EQ(after.started_at, before[i].started_at);
    EXPECT_EQ(after.finished_at, before[i].finished_at);
    EXPECT_EQ(after.progress.iteration, before[i].progress.iteration);
    EXPECT_EQ(after.progress.evaluations, before[i].progress.evaluations);
    EXPECT_EQ(after.best.has_value(), before[i].best.has_value());
    if (after.best) {
      EXPECT_EQ(after.best->cost, before[i].best->cost);
      EXPECT_EQ(after.best->gains, before[i].best->gains);
    }
    EXPECT_EQ(after.stop_reason, before[i].stop_reason);
    EXPECT_EQ(after.idempotency_key, before[i].idempotency_key);
    EXPECT_EQ(*store->history(before[i].id, 0), histories[i]);
  }
  EXPECT_EQ(json::parse(*store->result("job-1")), result);
  EXPECT_EQ(store->insert(new_job(spec)).id, "job-4");
}

TEST(SqliteJobStore, RewindReturnsTheLastCheckpointAndDropsTheHistoryAfterIt) {
  TempDir dir;
  const JobSpec spec = small_job_spec(4, 10);
  const auto run = recorded_run(spec);
  auto options = sqlite_options(dir.file("jobs.db"));
  options.checkpoint_every = 3;  // checkpoints after iterations 3, 6, 9
  auto store = server::open_sqlite_job_store(options);
  const std::string id = store->insert(new_job(spec)).id;
  store->mark_running(id, std::chrono::system_clock::now());
  for (std::size_t i = 0; i < 8; ++i) store->record_iteration(id, run[i].update, run[i].swarm);
  EXPECT_EQ(store->history(id, 0)->size(), 8u);
  const server::ResumePoint p = store->rewind(id);
  ASSERT_TRUE(p.swarm);
  EXPECT_EQ(p.swarm->iteration, 6u);
  EXPECT_EQ(wire::to_json(*p.swarm), wire::to_json(run[5].swarm));  // exact
  ASSERT_EQ(p.history.size(), 6u);
  for (std::size_t i = 0; i < 6; ++i) EXPECT_EQ(p.history[i], run[i].update.entry);
  const auto job = *store->find(id);
  EXPECT_EQ(job.status, JobStatus::queued);
  EXPECT_EQ(job.progress.iteration, 6u);
  EXPECT_EQ(job.progress.evaluations, 24u);
  EXPECT_EQ(job.best->cost, run[5].update.best.cost);
  EXPECT_EQ(job.best->gains, run[5].update.best.gains);
  EXPECT_EQ(store->history(id, 0)->size(), 6u);
  // Running again re-records iterations 7.. (the cadence continues from the checkpoint).
  store->mark_running(id, std::chrono::system_clock::now());
  for (std::size_t i = 6; i < 10; ++i) store->record_iteration(id, run[i].update, run[i].swarm);
  EXPECT_EQ(*store->history(id, 0), [&] {
    std::vector<server::HistoryEntry> all;
    for (const auto& r : run) all.push_back(r.update.entry);
    return all;
  }());
  EXPECT_EQ(store->rewind(id).swarm->iteration, 9u);
}

TEST(SqliteJobStore, CheckpointsByTimeAndSuspendKeepsTheLastIteration) {
  TempDir dir;
  const JobSpec spec = small_job_spec(4, 10);
  const auto run = recorded_run(spec);
  auto options = sqlite_options(dir.file("jobs.db"));
  options.checkpoint_every = 0;
  options.checkpoint_seconds = 0.05;
  auto store = server::open_sqlite_job_store(options);
  const std::string id = store->insert(new_job(spec)).id;
  store->mark_running(id, std::chrono::system_clock::now());
  store->record_iteration(id, run[0].update, run[0].swarm);  // too soon: no checkpoint
  std::this_thread::sleep_for(60ms);
  store->record_iteration(id, run[1].update, run[1].swarm);  // due
  store->record_iteration(id, run[2].update, run[2].swarm);
  store->suspend(id, run[2].swarm);  // a graceful stop after iteration 3
  EXPECT_EQ(store->find(id)->status, JobStatus::running);
  const server::ResumePoint p = store->rewind(id);
  ASSERT_TRUE(p.swarm);
  EXPECT_EQ(p.swarm->iteration, 3u);
  EXPECT_EQ(p.history.size(), 3u);
  // A suspend with a swarm that is not the last recorded iteration is ignored.
  store->mark_running(id, std::chrono::system_clock::now());
  store->suspend(id, run[0].swarm);
  EXPECT_EQ(store->rewind(id).swarm->iteration, 3u);
}

TEST(SqliteJobStore, TheRunningTimeTravelsWithTheCheckpoint) {
  TempDir dir;
  const JobSpec spec = small_job_spec(4, 10);
  auto run = recorded_run(spec);
  for (std::size_t i = 0; i < run.size(); ++i)
    run[i].update.elapsed_seconds = 1.5 * static_cast<double>(i + 1);
  auto options = sqlite_options(dir.file("jobs.db"));
  options.checkpoint_every = 3;
  auto store = server::open_sqlite_job_store(options);
  const std::string id = store->insert(new_job(spec)).id;
  store->mark_running(id, std::chrono::system_clock::now());
  for (std::size_t i = 0; i < 8; ++i) store->record_iteration(id, run[i].update, run[i].swarm);
  EXPECT_EQ(store->find(id)->run_seconds, 12.0);  // the job's, up to its last iteration
  // Checkpoint after iteration 6: the time up to there, not up to iteration 8.
  EXPECT_EQ(store->rewind(id).elapsed_seconds, 9.0);
  EXPECT_EQ(store->find(id)->run_seconds, 9.0);
  store->mark_running(id, std::chrono::system_clock::now());
  for (std::size_t i = 6; i < 8; ++i) store->record_iteration(id, run[i].update, run[i].swarm);
  store->suspend(id, run[7].swarm);  // a graceful stop keeps the time of its last iteration
  EXPECT_EQ(store->rewind(id).elapsed_seconds, 12.0);
  // A job without a checkpoint starts afresh, at zero.
  const std::string fresh = store->insert(new_job(spec)).id;
  store->mark_running(fresh, std::chrono::system_clock::now());
  EXPECT_EQ(store->rewind(fresh).elapsed_seconds, 0.0);
}

TEST(SqliteJobStore, FinishDropsTheCheckpoint) {
  const JobSpec spec = small_job_spec();
  const auto run = recorded_run(spec);
  auto store = server::open_sqlite_job_store(sqlite_options(":memory:"));
  EXPECT_FALSE(store->durable());
  const std::string id = store->insert(new_job(spec)).id;
  store->mark_running(id, std::chrono::system_clock::now());
  store->record_iteration(id, run[0].update, run[0].swarm);
  JobOutcome out;
  out.status = JobStatus::cancelled;
  out.finished_at = std::chrono::system_clock::now();
  store->finish(id, out);
  EXPECT_FALSE(store->rewind(id).swarm);
}

// ---------------------------------------------------------------------------------------------
// SQLite: the file itself.

/// Runs `sql` on a database file directly and returns the first column of the first row.
std::string sql_value(const std::string& path, const std::string& sql) {
  sqlite3* db = nullptr;
  sqlite3_open_v2(path.c_str(), &db, SQLITE_OPEN_READWRITE, nullptr);
  sqlite3_stmt* s = nullptr;
  std::string out;
  if (sqlite3_prepare_v2(db, sql.c_str(), -1, &s, nullptr) == SQLITE_OK &&
      sqlite3_step(s) == SQLITE_ROW && sqlite3_column_text(s, 0)) {
    out = reinterpret_cast<const char*>(sqlite3_column_text(s, 0));
  }
  sqlite3_finalize(s);
  sqlite3_close(db);
  return out;
}

/// Runs every statement of `sql` on a database file directly; returns SQLite's error, if any.
std::string sql_exec(const std::string& path, const std::string& sql) {
  sqlite3* db = nullptr;
  sqlite3_open_v2(path.c_str(), &db, SQLITE_OPEN_READWRITE, nullptr);
  char* error = nullptr;
  sqlite3_exec(db, sql.c_str(), nullptr, nullptr, &error);
  std::string out = error ? error : "";
  sqlite3_free(error);
  sqlite3_close(db);
  return out;
}

StoreError::Kind open_error(const server::SqliteStoreOptions& options, std::string* message) {
  try {
    (void)server::open_sqlite_job_store(options);
  } catch (const StoreError& e) {
    if (message) *message = e.what();
    return e.kind();
  }
  ADD_FAILURE() << options.path << " opened";
  return StoreError::Kind::unavailable;
}

TEST(SqliteJobStore, SchemaIsVersionedWalAndCascades) {
  TempDir dir;
  const std::string path = dir.file("jobs.db");
  {
    auto store = server::open_sqlite_job_store(sqlite_options(path));
    const JobSpec spec = small_job_spec();
    const auto run = recorded_run(spec);
    (void)store->insert(new_job(spec));
    store->mark_running("job-1", std::chrono::system_clock::now());
    store->record_iteration("job-1", run[0].update, run[0].swarm);
    JobOutcome out;
    out.status = JobStatus::succeeded;
    out.result = json::object();
    out.finished_at = std::chrono::system_clock::now();
    store->finish("job-1", out);
    EXPECT_TRUE(store->purge("job-1"));
  }
  EXPECT_EQ(sql_value(path, "SELECT max(version) FROM schema_migrations"),
            std::to_string(server::sqlite_schema_version()));
  EXPECT_EQ(sql_value(path, "PRAGMA journal_mode"), "wal");
  EXPECT_EQ(sql_value(path, "PRAGMA application_id"),
            std::to_string(server::detail::kApplicationId));
  EXPECT_EQ(sql_value(path, "PRAGMA auto_vacuum"), "2");            // incremental
  EXPECT_EQ(sql_value(path, "SELECT count(*) FROM history"), "0");  // cascaded
  EXPECT_EQ(sql_value(path, "SELECT count(*) FROM results"), "0");
  // Opening again does not apply the migrations again.
  { auto again = server::open_sqlite_job_store(sqlite_options(path)); }
  EXPECT_EQ(sql_value(path, "SELECT count(*) FROM schema_migrations"),
            std::to_string(server::sqlite_schema_version()));
}

TEST(SqliteJobStore, MigrationsRunInOrderEachAllOrNothing) {
  using server::detail::Migration;
  TempDir dir;
  const std::string path = dir.file("jobs.db");
  {
    auto store = server::open_sqlite_job_store(sqlite_options(path));
    (void)store->insert(new_job(small_job_spec()));
  }
  namespace sq = server::detail::sqlite;
  std::vector<Migration> list(server::detail::migrations().begin(),
                              server::detail::migrations().end());
  const int v = list.back().version;
  list.push_back(Migration{v + 1, "a note per job", "ALTER TABLE jobs ADD COLUMN note TEXT;"});
  {
    sq::Database db(path, SQLITE_OPEN_READWRITE);
    server::detail::migrate(db, list);
    EXPECT_EQ(server::detail::schema_version(db), v + 1);
  }
  EXPECT_EQ(sql_value(path, "SELECT count(*) FROM jobs"), "1");  // data kept
  // A failing migration leaves the database where it was, and says which one failed.
  list.push_back(
      Migration{v + 2, "broken", "CREATE TABLE extra (x); SELECT nonsense FROM nowhere;"});
  {
    sq::Database db(path, SQLITE_OPEN_READWRITE);
    try {
      server::detail::migrate(db, list);
      ADD_FAILURE() << "a broken migration went through";
    } catch (const StoreError& e) {
      EXPECT_NE(std::string(e.what()).find("schema version " + std::to_string(v + 2)),
                std::string::npos)
          << e.what();
    }
    EXPECT_EQ(server::detail::schema_version(db), v + 1);
  }
  EXPECT_EQ(sql_value(path, "SELECT count(*) FROM sqlite_master WHERE name = 'extra'"), "0");
  // This build does not know v + 1: the database is newer than it, refused untouched.
  const std::string bytes = read_bytes(path);
  std::string message;
  EXPECT_EQ(open_error(sqlite_options(path), &message), StoreError::Kind::incompatible);
  EXPECT_NE(message.find("newer ehatune"), std::string::npos) << message;
  EXPECT_EQ(read_bytes(path), bytes);
}

TEST(SqliteJobStore, AnUpgradeFromSchemaOneKeepsAJobInFlightResumable) {
  TempDir dir;
  const std::string path = dir.file("jobs.db");
  const JobSpec spec = small_job_spec(4, 10);
  const auto run = recorded_run(spec);
  {
    auto store = server::open_sqlite_job_store(sqlite_options(path));
    const std::string id = store->insert(new_job(spec)).id;
    store->mark_running(id, std::chrono::system_clock::now());
    for (std::size_t i = 0; i < 3; ++i) store->record_iteration(id, run[i].update, run[i].swarm);
  }
  // What an ehatune of schema 1 left behind: the same job, without the columns of migration 2.
  ASSERT_EQ(sql_exec(path,
                     "ALTER TABLE jobs DROP COLUMN run_seconds; "
                     "ALTER TABLE checkpoints DROP COLUMN run_seconds; "
                     "DELETE FROM schema_migrations WHERE version = 2;"),
            "");
  ASSERT_EQ(sql_value(path, "SELECT max(version) FROM schema_migrations"), "1");
  ASSERT_EQ(sql_value(path,
                      "SELECT count(*) FROM pragma_table_info('jobs') "
                      "WHERE name = 'run_seconds'"),
            "0");

  auto store = server::open_sqlite_job_store(sqlite_options(path));
  EXPECT_EQ(sql_value(path, "SELECT max(version) FROM schema_migrations"), "2");
  ASSERT_EQ(store->unfinished().size(), 1u);
  const server::ResumePoint p = store->rewind("job-1");
  ASSERT_TRUE(p.swarm);
  EXPECT_EQ(wire::to_json(*p.swarm), wire::to_json(run[2].swarm));  // exact
  EXPECT_EQ(p.history.size(), 3u);
  EXPECT_EQ(p.elapsed_seconds, 0.0);  // not known before schema 2
}

TEST(SqliteJobStore, RefusesAnotherApplicationsDatabaseUntouched) {
  TempDir dir;
  const std::string path = dir.file("other.db");
  {
    sqlite3* db = nullptr;
    sqlite3_open(path.c_str(), &db);
    sqlite3_exec(db, "CREATE TABLE photos (id INTEGER)", nullptr, nullptr, nullptr);
    sqlite3_close(db);
  }
  const std::string bytes = read_bytes(path);
  std::string message;
  EXPECT_EQ(open_error(sqlite_options(path), &message), StoreError::Kind::incompatible);
  EXPECT_NE(message.find("another application"), std::string::npos) << message;
  EXPECT_EQ(read_bytes(path), bytes);
}

TEST(SqliteJobStore, RefusesAFileThatIsNotADatabaseAndLeavesItAlone) {
  TempDir dir;
  const std::string path = dir.file("garbage.db");
  std::string garbage;
  for (int i = 0; i < 8192; ++i) garbage += static_cast<char>((i * 7919) % 251);
  write_bytes(path, garbage);
  std::string message;
  EXPECT_EQ(open_error(sqlite_options(path), &message), StoreError::Kind::corrupt);
  EXPECT_NE(message.find(path), std::string::npos) << message;
  EXPECT_NE(message.find("left untouched"), std::string::npos) << message;
  EXPECT_EQ(read_bytes(path), garbage);
}

TEST(SqliteJobStore, RefusesADatabaseWithDamagedPages) {
  TempDir dir;
  const std::string path = dir.file("jobs.db");
  {
    auto store = server::open_sqlite_job_store(sqlite_options(path));
    const JobSpec spec = small_job_spec(4, 20);
    const auto run = recorded_run(spec);
    for (int j = 0; j < 20; ++j) {
      const std::string id = store->insert(new_job(spec)).id;
      store->mark_running(id, std::chrono::system_clock::now());
      for (const auto& r : run) store->record_iteration(id, r.update, r.swarm);
    }
  }
  sql_value(path, "VACUUM");  // every page in use: the scribble below hits b-tree pages
  std::string bytes = read_bytes(path);
  ASSERT_GT(bytes.size(), 40000u);
  // Scribble over the middle of the file (b-tree pages), not the header.
  for (std::size_t i = bytes.size() / 2; i < bytes.size() / 2 + 3000; ++i) bytes[i] = '\x5a';
  write_bytes(path, bytes);
  std::string message;
  EXPECT_EQ(open_error(sqlite_options(path), &message), StoreError::Kind::corrupt);
  EXPECT_NE(message.find("integrity"), std::string::npos) << message;
  EXPECT_EQ(read_bytes(path), bytes);
}

TEST(SqliteJobStore, RefusesAReadOnlyFileWithAClearMessage) {
  TempDir dir;
  const std::string path = dir.file("jobs.db");
  {
    auto store = server::open_sqlite_job_store(sqlite_options(path));
    (void)store->insert(new_job(small_job_spec()));
  }
  ::chmod(path.c_str(), 0444);
  const std::string bytes = read_bytes(path);
  // Root writes anything: drop to nobody in a child (the directory stays writable for it, so it
  // is the file's mode that refuses).
  ::chmod(dir.path().c_str(), 0777);
  int pipefd[2];
  ASSERT_EQ(::pipe(pipefd), 0);
  const pid_t child = ::fork();
  if (child == 0) {
    ::close(pipefd[0]);
    if (running_as_root() && (::setgid(65534) != 0 || ::setuid(65534) != 0)) ::_exit(3);
    int code = 1;
    std::string message = "opened";
    try {
      (void)server::open_sqlite_job_store(sqlite_options(path));
    } catch (const StoreError& e) {
      message = e.what();
      code = e.kind() == StoreError::Kind::read_only ? 0 : 2;
    }
    [[maybe_unused]] const ssize_t n = ::write(pipefd[1], message.data(), message.size());
    ::_exit(code);
  }
  ::close(pipefd[1]);
  std::string message;
  char buffer[1024];
  for (ssize_t n; (n = ::read(pipefd[0], buffer, sizeof buffer)) > 0;) message.append(buffer, n);
  ::close(pipefd[0]);
  int status = 0;
  ::waitpid(child, &status, 0);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0) << message;
  EXPECT_NE(message.find("read-only"), std::string::npos) << message;
  EXPECT_EQ(read_bytes(path), bytes);
  ::chmod(path.c_str(), 0644);
  EXPECT_EQ(server::open_sqlite_job_store(sqlite_options(path))->counts().of(JobStatus::queued),
            1u);
}

TEST(SqliteJobStore, OneServicePerDatabase) {
  TempDir dir;
  const std::string path = dir.file("jobs.db");
  auto first = server::open_sqlite_job_store(sqlite_options(path));
  std::string message;
  EXPECT_EQ(open_error(sqlite_options(path), &message), StoreError::Kind::in_use);
  EXPECT_NE(message.find("pid " + std::to_string(::getpid())), std::string::npos) << message;
  first.reset();
  EXPECT_NO_THROW((void)server::open_sqlite_job_store(sqlite_options(path)));
}

TEST(SqliteJobStore, AFullDatabaseRefusesWritesAtomicallyAndKeepsItsData) {
  TempDir dir;
  const std::string path = dir.file("jobs.db");
  const JobSpec spec = small_job_spec(4, 30);
  const auto run = recorded_run(spec);
  {
    auto store = server::open_sqlite_job_store(sqlite_options(path));
    (void)store->insert(new_job(spec));
  }
  const auto pages = std::stoull(sql_value(path, "PRAGMA page_count"));
  auto options = sqlite_options(path);
  options.max_page_count = pages + 2;  // a disk with two pages to spare
  auto store = server::open_sqlite_job_store(options);
  store->mark_running("job-1", std::chrono::system_clock::now());
  std::size_t recorded = 0;
  std::optional<StoreError> full;
  for (const auto& r : run) {
    try {
      store->record_iteration("job-1", r.update, r.swarm);
      ++recorded;
    } catch (const StoreError& e) {
      full = e;
      break;
    }
  }
  ASSERT_TRUE(full) << "never full";
  EXPECT_EQ(full->kind(), StoreError::Kind::full);
  EXPECT_NE(std::string(full->what()).find("full"), std::string::npos);
  // The failed iteration left nothing behind: history and progress are the last good ones.
  EXPECT_EQ(store->history("job-1", 0)->size(), recorded);
  EXPECT_EQ(store->find("job-1")->progress.iteration, recorded);
  server::NewJob big = new_job(spec);
  big.name = std::string(20000, 'x');  // needs pages the database cannot have
  EXPECT_THROW((void)store->insert(big), StoreError);
  EXPECT_EQ(store->counts().of(JobStatus::running), 1u);
  store.reset();
  // With room again, everything written before is there.
  auto reopened = server::open_sqlite_job_store(sqlite_options(path));
  EXPECT_EQ(reopened->history("job-1", 0)->size(), recorded);
  EXPECT_EQ(reopened->insert(new_job(spec)).id, "job-2");
}

TEST(SqliteJobStore, AFullDatabaseAnswers503ForWritesAndStillServesReads) {
  TempDir dir;
  const std::string path = dir.file("jobs.db");
  {
    auto store = server::open_sqlite_job_store(sqlite_options(path));
    (void)store->insert(new_job(small_job_spec()));
  }
  auto options = sqlite_options(path);
  options.max_page_count = std::stoull(sql_value(path, "PRAGMA page_count"));
  server::ServiceOptions service;
  // A disk with no page to spare (job-1, queued, is taken up at start and runs meanwhile).
  service.store = server::open_sqlite_job_store(options);
  TestServer server(test_config(), std::move(service));
  auto client = server.client();
  // Submissions fill the last free space; then one is refused.
  int status = 0;
  std::string body;
  for (int i = 0; i < 200 && status != 503; ++i) {
    const auto r = post_json(client, "/v1/jobs", small_spec(2, 2, 0.02).dump());
    ASSERT_TRUE(r);
    status = r->status;
    body = r->body;
    if (status == 503) {
      EXPECT_FALSE(r->get_header_value("Retry-After").empty());
    }
  }
  ASSERT_EQ(status, 503) << body;
  EXPECT_EQ(json::parse(body).at("error").at("code"), "store_unavailable");
  EXPECT_NE(json::parse(body).at("error").at("message").get<std::string>().find("full"),
            std::string::npos)
      << body;
  const auto list = client.Get("/v1/jobs");
  ASSERT_TRUE(list);
  EXPECT_EQ(list->status, 200);
  EXPECT_EQ(client.Get("/v1/jobs/job-1")->status, 200);
  EXPECT_EQ(client.Get("/healthz")->status, 200);
}

TEST(SqliteJobStore, RetentionDeletesOldFinishedJobsAtOpen) {
  TempDir dir;
  const std::string path = dir.file("jobs.db");
  const auto now = std::chrono::system_clock::now();
  {
    auto store = server::open_sqlite_job_store(sqlite_options(path));
    for (int i = 0; i < 3; ++i) (void)store->insert(new_job(small_job_spec()));
    JobOutcome out;
    out.status = JobStatus::succeeded;
    out.result = json::object();
    out.finished_at = now - 72h;
    store->finish("job-1", out);
    out.finished_at = now - 1h;
    store->finish("job-2", out);
  }
  auto options = sqlite_options(path);
  options.retention = std::chrono::hours(48);
  auto store = server::open_sqlite_job_store(options);
  EXPECT_FALSE(store->find("job-1"));
  EXPECT_TRUE(store->find("job-2"));
  EXPECT_TRUE(store->find("job-3"));
}

TEST(SqliteJobStore, RetentionSweepsWhileRunning) {
  auto options = sqlite_options(":memory:");
  options.retention = std::chrono::seconds(1);
  auto store = server::open_sqlite_job_store(options);
  (void)store->insert(new_job(small_job_spec()));
  JobOutcome out;
  out.status = JobStatus::cancelled;
  out.finished_at = std::chrono::system_clock::now();
  store->finish("job-1", out);
  const auto deadline = std::chrono::steady_clock::now() + 10s;
  while (store->find("job-1") && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(50ms);
  }
  EXPECT_FALSE(store->find("job-1"));
}

TEST(SqliteJobStore, OptionsThatCannotWorkAreRefused) {
  auto o = sqlite_options(":memory:");
  o.checkpoint_every = 0;
  EXPECT_THROW(server::validate(o), std::invalid_argument);
  o.checkpoint_seconds = 2.0;
  EXPECT_NO_THROW(server::validate(o));
  EXPECT_THROW(server::validate(sqlite_options("")), std::invalid_argument);
  std::string message;
  EXPECT_EQ(open_error(sqlite_options("/nonexistent-dir/x/jobs.db"), &message),
            StoreError::Kind::unavailable);
  EXPECT_NE(message.find("/nonexistent-dir/x/jobs.db"), std::string::npos) << message;
}

}  // namespace
}  // namespace ehatune::test
