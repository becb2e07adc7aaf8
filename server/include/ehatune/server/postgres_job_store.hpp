#pragma once
/// @file postgres_job_store.hpp
/// The job store several replicas of `ehatune serve` share: one PostgreSQL database, chosen by
/// `--db postgresql://USER@HOST:PORT/DBNAME` (a libpq URI; the password comes from PGPASSWORD,
/// PGPASSFILE or the `db-password` setting and never appears in a message). It keeps what the
/// SQLite store keeps (spec, status, timestamps, progress, best, history, result, errors, and a
/// checkpoint of the swarm written in the same transaction as its iteration) and adds the shared
/// queue and the leases of job_leases.hpp.
///
/// Schema. Versioned (table `schema_migrations`); the migrations run at open, each in its own
/// transaction under `pg_advisory_xact_lock`, so replicas that start at once migrate once. A
/// database of a newer schema, or another application's tables, is refused with a StoreError.
///
/// Notifications. Every write that others may wait for sends `NOTIFY ehatune_jobs` (in its
/// transaction, so it is delivered at commit) with "<kind>:<sequence>"; a listener thread on a
/// connection of its own passes them to the SharedJobStore listener, and while it cannot listen it
/// reports StoreEvent::unknown every poll period, so waiting readers fall back to polling.

#include <chrono>
#include <cstddef>
#include <memory>
#include <string>
#include <string_view>

#include "ehatune/server/job_leases.hpp"

namespace ehatune::server {

struct PostgresStoreOptions {
  std::string uri;         ///< postgresql://USER@HOST:PORT/DBNAME (libpq URI)
  std::string password;    ///< empty: libpq's own sources (PGPASSWORD, PGPASSFILE, ~/.pgpass)
  std::string replica_id;  ///< owner name of this replica's leases; empty: hostname-pid
  /// A lease runs out this long after its last renewal (`lease-seconds`).
  std::chrono::milliseconds lease{15000};
  /// Checkpoint cadence, as SqliteStoreOptions.
  std::size_t checkpoint_every = 1;
  double checkpoint_seconds = 0.0;
  /// Finished jobs are deleted this long after they finished; 0 keeps them forever.
  std::chrono::seconds retention{0};
  std::size_t connections = 4;  ///< pool size (the listener has one more of its own)
  /// While notifications cannot be received: how often waiting readers are told to look again.
  std::chrono::milliseconds poll{500};
};

/// True for a `--db` value that names a PostgreSQL database ("postgresql://", "postgres://").
[[nodiscard]] bool is_postgres_uri(std::string_view db);

/// Throws std::invalid_argument for options that cannot work.
void validate(const PostgresStoreOptions& options);

/// Connects, creates or migrates the schema, registers the replica and starts listening.
/// Throws StoreError.
[[nodiscard]] std::unique_ptr<SharedJobStore> open_postgres_job_store(
    const PostgresStoreOptions& options);

/// The schema version this build creates and migrates to.
[[nodiscard]] int postgres_schema_version();

struct ServerConfig;
/// The store options of `ehatune serve`'s settings (db, db-password, replica-id, lease-seconds,
/// checkpoint-every, checkpoint-seconds, retention).
[[nodiscard]] PostgresStoreOptions postgres_store_options(const ServerConfig& config);

/// `uri` without its password, for messages.
[[nodiscard]] std::string redact_postgres_uri(std::string_view uri);

}  // namespace ehatune::server
