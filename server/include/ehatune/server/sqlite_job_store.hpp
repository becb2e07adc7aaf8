#pragma once
/// @file sqlite_job_store.hpp
/// The durable job store: one embedded SQLite database file (WAL mode, synchronous=FULL, so a
/// committed write survives a power cut). Everything about a job is kept: spec, status,
/// timestamps, progress, best, the whole history, the result, errors, and a checkpoint of the
/// swarm written in the same transaction as the iteration it follows. A restarted service resumes
/// each unfinished job from its checkpoint (JobStore::unfinished, JobStore::rewind).
///
/// The schema is versioned (table `schema_migrations`); migrations run in order at open, each in
/// its own transaction. A database of a newer schema, another application's database, a corrupt
/// or read-only file, or one that another `ehatune serve` holds is refused with a StoreError that
/// says so, and the file is left untouched.

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include "ehatune/server/job_store.hpp"

namespace ehatune::server {

struct SqliteStoreOptions {
  std::string path;  ///< database file; ":memory:" for a private in-memory database (tests)
  /// Checkpoint cadence: after every `checkpoint_every`-th iteration, or when `checkpoint_seconds`
  /// have passed since the job's last checkpoint, whichever comes first. 0 turns a rule off (not
  /// both). The history is written after every iteration regardless; a resumed job re-runs the
  /// iterations after its checkpoint, which give the same entries again.
  std::size_t checkpoint_every = 1;
  double checkpoint_seconds = 0.0;
  /// Finished jobs are deleted this long after they finished (checked at open and then every
  /// tenth of the period, at most hourly); 0 keeps them forever.
  std::chrono::seconds retention{0};
  std::chrono::milliseconds busy_timeout{5000};
  /// Runs `PRAGMA quick_check` at open (a corrupt file is refused at start, not at first use).
  bool integrity_check = true;
  /// For tests: cap the database at this many pages, which simulates a full disk.
  std::optional<std::uint64_t> max_page_count;
};

/// Throws std::invalid_argument for options that cannot work (both cadence rules off).
void validate(const SqliteStoreOptions& options);

/// Opens (creating and migrating when needed) the database. A file database is locked for this
/// process (`<path>.lock`, flock) until the store is destroyed. Throws StoreError.
[[nodiscard]] std::unique_ptr<JobStore> open_sqlite_job_store(const SqliteStoreOptions& options);

/// The schema version this build creates and migrates to.
[[nodiscard]] int sqlite_schema_version();

}  // namespace ehatune::server
