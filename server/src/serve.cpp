#include "ehatune/server/serve.hpp"

#include <pthread.h>
#include <sys/resource.h>
#include <algorithm>
#include <atomic>
#include <csignal>
#include <ctime>
#include <ostream>
#include <thread>

#include "ehatune/server/config_file.hpp"
#include "ehatune/server/service.hpp"
#include "ehatune/server/postgres_job_store.hpp"
#include "ehatune/server/sqlite_job_store.hpp"

namespace ehatune::server {

namespace {

/// Blocks SIGTERM, SIGINT and SIGHUP in this thread and the threads it starts, so that only
/// sigwait sees them; restores the previous mask on scope exit.
class BlockedSignals {
 public:
  BlockedSignals() {
    sigemptyset(&set_);
    sigaddset(&set_, SIGTERM);
    sigaddset(&set_, SIGINT);
    sigaddset(&set_, SIGHUP);
    pthread_sigmask(SIG_BLOCK, &set_, &previous_);
  }
  ~BlockedSignals() { pthread_sigmask(SIG_SETMASK, &previous_, nullptr); }
  BlockedSignals(const BlockedSignals&) = delete;
  BlockedSignals& operator=(const BlockedSignals&) = delete;

  /// The signal received within `timeout`, or 0.
  int wait(std::chrono::milliseconds timeout) const {
    const auto ns = std::chrono::duration_cast<std::chrono::nanoseconds>(timeout).count();
    const timespec ts{static_cast<std::time_t>(ns / 1'000'000'000),
                      static_cast<long>(ns % 1'000'000'000)};
    const int s = sigtimedwait(&set_, nullptr, &ts);
    return s > 0 ? s : 0;
  }

 private:
  sigset_t set_{};
  sigset_t previous_{};
};

/// SIGHUP: reads the auth-tokens file again and puts its tokens in force; a file that cannot
/// be read or holds no valid token leaves the tokens in force as they are.
void reload_auth_tokens(Service& service, const ServerConfig& config, std::ostream& out) {
  if (config.auth_tokens_file.empty()) {
    out << "ehatune serve: SIGHUP: no auth-tokens file is configured; nothing to reload"
        << std::endl;
    return;
  }
  try {
    std::vector<std::string> tokens = load_auth_tokens(config.auth_tokens_file);
    const std::size_t n = tokens.size();
    service.replace_auth_tokens(std::move(tokens));
    out << "ehatune serve: SIGHUP: " << n << " bearer token(s) from " << config.auth_tokens_file
        << " in force" << std::endl;
  } catch (const std::exception& e) {
    out << "ehatune serve: SIGHUP: kept the tokens in force: " << e.what() << std::endl;
  }
}

/// Raises the soft limit of open files to what max-connections needs (up to the hard limit):
/// Debian's default soft limit, 1024, is about max-connections alone. Says so when it cannot.
void raise_open_files(const ServerConfig& config, std::ostream& out) {
  // Each connection is a socket; beyond that the database, the log and the listener.
  const rlim_t need = static_cast<rlim_t>(config.max_connections) + 128;
  rlimit r{};
  if (::getrlimit(RLIMIT_NOFILE, &r) != 0 || r.rlim_cur >= need) return;
  r.rlim_cur = r.rlim_max == RLIM_INFINITY ? need : std::min(need, r.rlim_max);
  ::setrlimit(RLIMIT_NOFILE, &r);
  if (r.rlim_cur < need) {
    out << "ehatune serve: warning: at most " << r.rlim_cur << " open files (ulimit -n); "
        << "max-connections " << config.max_connections << " needs " << need << std::endl;
  }
}

}  // namespace

int serve(const ServerConfig& config, std::ostream& out, std::ostream& log) {
  const BlockedSignals signals;  // before any thread starts
  raise_open_files(config, out);
  // The job database (none given: in memory, for callers that build a ServerConfig themselves).
  if (!config.db.empty()) prepare_data_dir(config);
  const bool postgres = is_postgres_uri(config.db);  // replicas share it (postgres_job_store.hpp)
  std::unique_ptr<JobStore> store =
      config.db.empty() ? make_memory_job_store()
      : postgres        ? open_postgres_job_store(postgres_store_options(config))
                        : open_sqlite_job_store(store_options(config));
  const bool durable = store->durable();
  Service service(config, ServiceOptions{&log, std::move(store), {}});
  if (!config.db.empty()) {
    const JobManager::RecoveryReport& r = service.jobs().recovery();
    std::size_t jobs = 0;
    for (std::size_t n : service.jobs().stats().jobs.by_status) jobs += n;
    out << "ehatune serve: job database " << redact_postgres_uri(config.db) << " (schema "
        << (postgres ? postgres_schema_version() : sqlite_schema_version())
        << (postgres ? ", replica " + service.jobs().stats().replica_id : "")
        << ", " << jobs << " job(s)" << (durable ? "" : ", in memory: jobs end with the process")
        << "); resumed " << r.resumed << ", restarted " << r.restarted << ", requeued "
        << r.requeued << " job(s)"
        << (r.failed ? ", " + std::to_string(r.failed) + " could not be resumed" : "") << std::endl;
  }
  out << "ehatune serve: authentication "
      << (config.auth_tokens.empty() ? std::string("off")
                                     : "on (" + std::to_string(config.auth_tokens.size()) +
                                           " bearer token(s) from " + config.auth_tokens_file + ")")
      << std::endl;
  const int port = service.bind();
  out << "ehatune serve: listening on " << (config.tls_cert.empty() ? "http" : "https")
      << "://" << config.host << ":" << port << " (threads "
      << (config.threads == 0 ? std::thread::hardware_concurrency() : config.threads)
      << ", max running jobs " << config.max_running_jobs << ", queue limit " << config.queue_limit
      << ")" << std::endl;

  std::atomic<bool> listen_returned{false};
  std::thread listener([&] {
    service.listen();
    listen_returned = true;
  });
  int signal = 0;
  while (signal == 0 && !listen_returned) {
    signal = signals.wait(std::chrono::milliseconds(200));
    if (signal == SIGHUP) {
      reload_auth_tokens(service, config, out);
      signal = 0;
    }
  }
  if (signal != 0) {
    out << "ehatune serve: " << (signal == SIGTERM ? "SIGTERM" : "SIGINT")
        << " received, shutting down" << std::endl;
  }
  const JobManager::ShutdownReport report = service.shutdown();
  listener.join();
  out << "ehatune serve: stopped; cancelled " << report.cancelled_running << " running and "
      << report.cancelled_queued << " queued job(s)";
  if (durable) {
    out << "; kept " << report.suspended_running + report.kept_parked << " running and "
        << report.kept_queued << " queued job(s), which continue at the next start";
  }
  out << std::endl;
  return 0;
}

}  // namespace ehatune::server
