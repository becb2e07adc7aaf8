#pragma once
/// @file config.hpp
/// Settings of `ehatune serve`, from defaults, environment variables and flags (flags win).

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "ehatune/core/job.hpp"

namespace ehatune::server {

struct ServerConfig {
  std::string host = "127.0.0.1";
  std::uint16_t port = 8080;         ///< 0: any free port (the bound one is reported)
  std::size_t threads = 0;           ///< oneTBB pool size and threads per job; 0: all hardware
  std::size_t max_running_jobs = 2;  ///< K: tuning jobs running at once
  std::size_t queue_limit = 64;      ///< Q: jobs waiting beyond the running ones; then 429
  std::size_t max_body_bytes = std::size_t{1} << 20;  ///< request bodies above this: 413
  std::size_t http_threads = 16;                      ///< connection threads kept ready when idle
  std::size_t sync_workers = 2;      ///< threads for /v1/simulate and /v1/ziegler-nichols
  std::size_t sync_queue_limit = 8;  ///< synchronous requests waiting beyond those; then 429
  /// Synchronous requests may take at most this many RK4 steps (a simulation T/h; Ziegler-Nichols
  /// 64 T/h), besides the job limits. 5e6 is about a second of one core.
  double sync_max_plant_steps = 5e6;
  JobLimits limits{};           ///< budget every spec is checked against
  int retry_after_seconds = 5;  ///< Retry-After of 429 answers

  // The job store (sqlite_job_store.hpp).
  std::string data_dir;  ///< where the default database lives; empty: default_data_dir()
  std::string db;        ///< job database file or ":memory:"; empty: <data_dir>/ehatune.db
  std::size_t checkpoint_every = 1;   ///< checkpoint the swarm every N iterations (0: by time)
  double checkpoint_seconds = 0.0;    ///< ... or once this many seconds passed (0: off)
  std::chrono::seconds retention{0};  ///< finished jobs are deleted this long after (0: kept)
  // Replicas on a PostgreSQL store (`db = postgresql://...`, postgres_job_store.hpp).
  double lease_seconds = 15.0;  ///< [s] a dead replica's jobs move to another after this
  std::string replica_id;       ///< owner name of this replica's leases; empty: hostname-pid
  std::string db_password;      ///< empty: PGPASSWORD / PGPASSFILE; never printed

  // The HTTP front (README "HTTP API", Limits; http_front.hpp).
  std::size_t max_connections = 1024;   ///< open at once; one more is answered 503 and closed
  std::size_t max_event_streams = 256;  ///< event-stream followers at once; beyond: 503
  /// Threads answering requests of plain connections (0: twice the cores, in [4, 64]).
  std::size_t http_workers = 0;
  double header_timeout = 5.0;          ///< [s] request line + headers from the first byte; 408
  double keep_alive_timeout = 5.0;      ///< [s] an idle keep-alive connection is closed after this
  double io_timeout = 10.0;             ///< [s] a stalled body read or answer write: closed
  std::string tls_cert;                 ///< PEM certificate (chain); with tls_key: HTTPS only
  std::string tls_key;                  ///< PEM private key of tls_cert
  /// Nice increment of the job runners and their oneTBB workers (0..19), so that HTTP requests
  /// never queue behind simulations on a busy machine; 0 leaves them at the service's priority.
  /// 19 by default: at 10 the jobs' threads still took slices that put about 1 ms on the p99 of
  /// polls under load (bench/load_polling.sh); an idle machine gives them every cycle either way.
  int worker_nice = 19;
  /// Setting `worker-nice idle`: the runners and their workers run SCHED_IDLE instead, only
  /// when a CPU has nothing else to run (a waking HTTP thread preempts them at once). On a
  /// machine busy with other work the jobs then crawl.
  bool worker_idle = false;

  // Bearer-token authentication of the /v1 routes (auth.hpp).
  std::string auth_tokens_file;          ///< one token per line; empty: no authentication
  std::vector<std::string> auth_tokens;  ///< the tokens read from it (load_auth_tokens)
};

/// The settings users may give, as `--name` flags, `EHATUNE_NAME` variables (upper case, `-` as
/// `_`) and `name = value` lines of a config file (config_file.hpp): host, port, threads,
/// max-running-jobs, queue-limit, data-dir, db, checkpoint-every, checkpoint-seconds, retention,
/// auth-tokens, max-connections, max-event-streams, header-timeout, keep-alive-timeout,
/// io-timeout, http-workers, tls-cert, tls-key, worker-nice.
[[nodiscard]] const std::vector<std::string>& setting_names();

/// Sets `name` (one of setting_names()) from text. `source` names where the value came from in
/// the error message. Throws std::invalid_argument for an unknown name or a bad value.
void apply_setting(ServerConfig& config, std::string_view name, std::string_view value,
                   std::string_view source);

/// The environment variable of a setting: "max-running-jobs" -> "EHATUNE_MAX_RUNNING_JOBS".
[[nodiscard]] std::string environment_variable(std::string_view name);

/// Applies every EHATUNE_* variable `lookup` finds (std::getenv semantics: nullptr when unset).
void apply_environment(ServerConfig& config, const std::function<const char*(const char*)>& lookup);

/// Throws std::invalid_argument when the settings cannot work together (K = 0, empty host).
void validate(const ServerConfig& config);

/// The value of a setting as text, in the form apply_setting reads ("30d" for a retention).
[[nodiscard]] std::string setting_value(const ServerConfig& config, std::string_view name);

}  // namespace ehatune::server
