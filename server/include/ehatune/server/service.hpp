#pragma once
/// @file service.hpp
/// The tuning service: the HTTP/JSON API (cpp-httplib) over a JobManager. Handlers are thin:
/// they parse and check the request, call the manager (or the synchronous runner) and write
/// JSON. See README.md "HTTP API" for the endpoints and status codes.

#include <iosfwd>
#include <memory>
#include <string>
#include <vector>

#include "ehatune/server/config.hpp"
#include "ehatune/server/job_manager.hpp"
#include "ehatune/server/job_store.hpp"

namespace ehatune::server {

/// What a caller may plug in (tests, serve()).
struct ServiceOptions {
  std::ostream* access_log = nullptr;  ///< one JSON line per request; nullptr: no log
  std::unique_ptr<JobStore> store;     ///< nullptr: an in-memory store
  TuningRunner runner;                 ///< empty: ehatune::run_tuning
};

class Service {
 public:
  /// Starts the job manager (its runner threads) and sets up the routes. Throws
  /// std::invalid_argument for an invalid config.
  explicit Service(ServerConfig config, ServiceOptions options = {});
  /// shutdown(), if not done yet.
  ~Service();
  Service(const Service&) = delete;
  Service& operator=(const Service&) = delete;

  /// Binds the listening socket to config.host:config.port (any free port when 0) and returns
  /// the port. Connections queue from here on. Throws std::runtime_error when it cannot bind.
  int bind();
  /// Serves until shutdown(); returns once the requests in flight are answered. Call bind() first.
  void listen();

  /// Graceful shutdown, safe from any thread and idempotent: new jobs are refused (503) at once,
  /// queued jobs are cancelled, running jobs are cancelled (they end `cancelled` within one
  /// iteration, keeping their history), the listener closes, requests in flight are answered and
  /// event streams end; returns after the runner threads have finished. Reports what it cancelled.
  JobManager::ShutdownReport shutdown();

  [[nodiscard]] int port() const;
  [[nodiscard]] const ServerConfig& config() const;
  [[nodiscard]] JobManager& jobs();
  /// Puts new bearer tokens in force for the requests that arrive from now on (config() keeps
  /// the ones read at start). Throws std::invalid_argument for an empty set while
  /// authentication is on: it stays on with the tokens in force.
  void replace_auth_tokens(std::vector<std::string> tokens);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace ehatune::server
