#include "sqlite_schema.hpp"

#include <array>
#include <chrono>
#include <string>

namespace ehatune::server::detail {

namespace {

// Times are nanoseconds since the Unix epoch (UTC), exact for std::chrono::system_clock; JSON
// columns hold what the API serves, written by nlohmann::json (doubles round-trip exactly).
constexpr std::string_view kSchema1 = R"sql(
CREATE TABLE schema_migrations (
  version     INTEGER PRIMARY KEY,
  description TEXT NOT NULL,
  applied_at  INTEGER NOT NULL
);
-- AUTOINCREMENT: the id of a purged job is never given again.
CREATE TABLE jobs (
  sequence         INTEGER PRIMARY KEY AUTOINCREMENT,
  name             TEXT NOT NULL,
  status           TEXT NOT NULL
                   CHECK (status IN ('queued', 'running', 'succeeded', 'failed', 'cancelled')),
  spec             TEXT NOT NULL,
  fingerprint      TEXT NOT NULL,
  idempotency_key  TEXT UNIQUE,
  iteration        INTEGER NOT NULL DEFAULT 0,
  iterations       INTEGER NOT NULL,
  evaluations      INTEGER NOT NULL DEFAULT 0,
  best_cost        REAL,
  best_status      TEXT,
  best_gains       TEXT,
  created_at       INTEGER NOT NULL,
  started_at       INTEGER,
  finished_at      INTEGER,
  error_code       TEXT,
  error_message    TEXT,
  stop_reason      TEXT,
  cancel_requested INTEGER NOT NULL DEFAULT 0
);
CREATE INDEX jobs_by_status ON jobs (status, sequence);
CREATE INDEX jobs_by_finished_at ON jobs (finished_at) WHERE finished_at IS NOT NULL;
CREATE TABLE history (
  job       INTEGER NOT NULL REFERENCES jobs (sequence) ON DELETE CASCADE,
  iteration INTEGER NOT NULL,
  entry     TEXT NOT NULL,
  PRIMARY KEY (job, iteration)
) WITHOUT ROWID;
-- The swarm after `iteration`, with the progress and best at that point.
CREATE TABLE checkpoints (
  job         INTEGER PRIMARY KEY REFERENCES jobs (sequence) ON DELETE CASCADE,
  iteration   INTEGER NOT NULL,
  evaluations INTEGER NOT NULL,
  swarm       TEXT NOT NULL,
  best_cost   REAL,
  best_status TEXT,
  best_gains  TEXT,
  written_at  INTEGER NOT NULL
);
CREATE TABLE results (
  job      INTEGER PRIMARY KEY REFERENCES jobs (sequence) ON DELETE CASCADE,
  document TEXT NOT NULL
);
)sql";

// The running time of a job up to its last recorded iteration and up to its checkpoint, so a
// resumed job's time budget (tuner.stop.max_seconds) counts the runs before the restart.
constexpr std::string_view kSchema2 = R"sql(
ALTER TABLE jobs ADD COLUMN run_seconds REAL NOT NULL DEFAULT 0;
ALTER TABLE checkpoints ADD COLUMN run_seconds REAL NOT NULL DEFAULT 0;
)sql";

constexpr std::array kMigrations{
    Migration{1, "jobs, history, checkpoints, results", kSchema1},
    Migration{2, "running seconds of jobs and checkpoints", kSchema2},
};

std::int64_t now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

}  // namespace

std::span<const Migration> migrations() {
  return kMigrations;
}

int schema_version(sqlite::Database& db) {
  const std::int64_t app = db.scalar_integer("PRAGMA application_id");
  const std::int64_t tables =
      db.scalar_integer("SELECT count(*) FROM sqlite_master WHERE type = 'table'");
  if (app == 0 && tables == 0) return 0;  // fresh
  if (app != kApplicationId) {
    throw StoreError(StoreError::Kind::incompatible,
                     "job database " + db.path() +
                         ": this SQLite database belongs to another application (application_id " +
                         std::to_string(app) + "); it was left untouched: point --db elsewhere");
  }
  const std::int64_t has_table = db.scalar_integer(
      "SELECT count(*) FROM sqlite_master WHERE type = 'table' AND name = 'schema_migrations'");
  if (has_table == 0) return 0;
  return static_cast<int>(db.scalar_integer("SELECT max(version) FROM schema_migrations"));
}

void migrate(sqlite::Database& db, std::span<const Migration> list) {
  const int current = schema_version(db);
  const int latest = list.empty() ? 0 : list.back().version;
  if (current > latest) {
    throw StoreError(StoreError::Kind::incompatible,
                     "job database " + db.path() + ": its schema is version " +
                         std::to_string(current) + ", written by a newer ehatune; this build " +
                         "knows versions up to " + std::to_string(latest) +
                         ". It was left untouched: run the newer ehatune, or restore a backup");
  }
  for (const Migration& m : list) {
    if (m.version <= current) continue;
    sqlite::Transaction t(db);
    try {
      db.exec(m.sql);
      db.exec("PRAGMA application_id = " + std::to_string(kApplicationId));
      db.query("INSERT INTO schema_migrations (version, description, applied_at) VALUES (?, ?, ?)")
          ->bind(1, std::int64_t{m.version})
          .bind(2, m.description)
          .bind(3, now_ns())
          .run();
    } catch (const StoreError& e) {
      throw StoreError(e.kind(), std::string(e.what()) + " (migration to schema version " +
                                     std::to_string(m.version) + "; the database stays at " +
                                     std::to_string(m.version - 1) + ")");
    }
    t.commit();
  }
}

}  // namespace ehatune::server::detail
