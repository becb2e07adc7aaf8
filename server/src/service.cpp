#include "ehatune/server/service.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <mutex>
#include <ostream>
#include <set>
#include <thread>

#include "api.hpp"
#include "auth.hpp"
#include "ehatune/server/access_log.hpp"
#include "ehatune/server/http_metrics.hpp"
#include "ehatune/server/routes.hpp"
#include "ehatune/server/sync_runner.hpp"
#include "ehatune/wire/spec_error.hpp"
#include "http_front.hpp"
// After Eigen: httplib.h brings <resolv.h>, whose `_res` macro breaks Eigen.
#include <httplib.h>

namespace ehatune::server {

using detail::ApiError;
using httplib::Request;
using httplib::Response;

namespace {

using SteadyClock = std::chrono::steady_clock;

/// Per-request bookkeeping from the pre-routing handler to the logger. cpp-httplib serves a
/// request from its headers to the end of its answer on one thread.
struct RequestScope {
  std::optional<SteadyClock::time_point> start;
  std::string route = "unmatched";
};
thread_local RequestScope t_request;

/// Methods cpp-httplib routes to handlers; others end in its own 400, or in our 404/405.
const std::set<std::string> kRoutedMethods{"GET",   "HEAD",   "POST",   "PUT",
                                           "PATCH", "DELETE", "OPTIONS"};
const std::set<std::string> kBodyMethods{"POST", "PUT", "PATCH"};

std::string join(const std::vector<std::string>& items) {
  std::string out;
  for (const std::string& s : items) out += (out.empty() ? "" : ", ") + s;
  return out;
}

ApiError method_not_allowed(const std::string& method, const std::string& route) {
  const std::string allow = join(allowed_methods(route));
  return ApiError(405, "method_not_allowed",
                  method + " is not allowed on " + route + " (allowed: " + allow + ")", "",
                  {{"Allow", allow}});
}

/// The error shape for statuses cpp-httplib sets itself (no body yet).
ApiError error_for_status(const Request& req, int status, std::size_t max_body_bytes) {
  switch (status) {
    case 400:
      return ApiError(400, "bad_request", "the request could not be parsed");
    case 404:
      return ApiError(404, "not_found", "no route for " + req.method + " " + req.path);
    case 413:
      return ApiError(
          413, "payload_too_large",
          "the request body exceeds the limit of " + std::to_string(max_body_bytes) + " bytes");
    case 414:
      return ApiError(414, "uri_too_long", "the request URI is too long");
    case 416:
      return ApiError(416, "range_not_satisfiable", "ranges are not supported");
    default:
      return ApiError(status, "http_" + std::to_string(status), "the request failed");
  }
}

std::chrono::milliseconds to_ms(double seconds) {
  return std::chrono::milliseconds(static_cast<std::int64_t>(std::llround(seconds * 1000.0)));
}

detail::FrontLimits front_limits(const ServerConfig& c) {
  detail::FrontLimits l;
  l.max_connections = c.max_connections;
  l.header_timeout = to_ms(c.header_timeout);
  l.keep_alive_timeout = to_ms(c.keep_alive_timeout);
  l.io_timeout = to_ms(c.io_timeout);
  l.warm_threads = c.http_threads;
  // Twice the cores by default: a worker that the scheduler sets aside for a job's thread (or
  // that waits in a send) leaves the others to take requests.
  l.workers = c.http_workers > 0
                  ? c.http_workers
                  : std::clamp<std::size_t>(2 * std::thread::hardware_concurrency(), 4, 64);
  l.retry_after_seconds = c.retry_after_seconds;
  return l;
}

ManagerOptions manager_options(const ServerConfig& c, TuningRunner runner) {
  ManagerOptions o{c.threads, c.max_running_jobs, c.queue_limit, std::move(runner)};
  o.worker_nice = c.worker_nice;
  o.worker_idle = c.worker_idle;
  return o;
}

/// Whether a request head (its line and headers) asks for an event stream, which holds its
/// thread while it follows the job.
bool asks_for_event_stream(std::string_view head) {
  if (!head.starts_with("GET ")) return false;
  std::string_view target = head.substr(4);
  target = target.substr(0, target.find_first_of(" \r\n"));
  const std::string route = match_route_path(target.substr(0, target.find('?')));
  for (const Route& r : routes()) {
    if (r.operation == Operation::job_events) return route == r.path;
  }
  return false;
}

SSL_CTX* tls_context(const ServerConfig& c) {
  return c.tls_cert.empty() ? nullptr : detail::make_tls_context(c.tls_cert, c.tls_key);
}

}  // namespace

struct Service::Impl {
  ServerConfig config;
  AccessLog access_log;
  HttpMetrics metrics;
  detail::BearerAuth auth{config.auth_tokens};  // off without tokens
  JobManager jobs;
  SyncRunner sync;
  std::atomic<std::uint64_t> sync_plant_steps{0};
  CancelToken sync_cancel;
  std::atomic<std::size_t> open_streams{0};  ///< event streams being served
  detail::Api api;
  detail::FrontServer http;
  int port = -1;

  std::atomic<bool> stopping{false};
  std::atomic<bool> listening{false};
  std::mutex shutdown_mutex;
  bool shut_down = false;
  JobManager::ShutdownReport shutdown_report;

  Impl(ServerConfig c, ServiceOptions options)
      : config((validate(c), std::move(c))),
        access_log(options.access_log),
        jobs(manager_options(config, std::move(options.runner)),
             options.store ? std::move(options.store) : make_memory_job_store()),
        sync(config.sync_workers, config.sync_queue_limit),
        api(detail::ApiContext{&config, &jobs, &sync, &metrics, sync_cancel, &sync_plant_steps,
                               [this] { return stopping.load(); }, &open_streams,
                               [this] { return front_metrics(); }}),
        http(front_limits(config), tls_context(config), asks_for_event_stream) {
    configure_http();
    register_routes();
  }

  /// The front's gauges and counters for /metrics.
  std::string front_metrics() const {
    const detail::FrontStats f = http.stats();
    std::string out;
    const auto metric = [&out](const char* name, const char* type, const char* help,
                               std::uint64_t value) {
      out += std::string("# HELP ") + name + " " + help + "\n# TYPE " + name + " " + type + "\n" +
             name + " " + std::to_string(value) + "\n";
    };
    metric("ehatune_http_open_connections", "gauge", "Connections open.", f.open_connections);
    metric("ehatune_http_connections_total", "counter", "Connections served.",
           f.accepted_connections);
    metric("ehatune_http_refused_connections_total", "counter",
           "Connections answered 503 over max-connections.", f.refused_connections);
    metric("ehatune_http_header_timeouts_total", "counter",
           "Requests whose headers did not arrive within header-timeout.", f.header_timeouts);
    metric("ehatune_http_own_thread_requests_total", "counter",
           "Requests given a thread of their own: event streams, bodies still arriving.",
           f.own_thread_requests);
    metric("ehatune_http_stalled_requests_total", "counter",
           "Requests that waited 50 ms for a busy worker, then got a thread.",
           f.stalled_requests);
    metric("ehatune_event_streams", "gauge", "Event streams being followed.", open_streams.load());
    return out;
  }

  void configure_http() {
    // Connections, keep-alive, timeouts and TLS: FrontServer (http_front.hpp). These two set the
    // socket's SO_RCVTIMEO/SO_SNDTIMEO, which bound blocking TLS reads and writes.
    const auto io = to_ms(config.io_timeout);
    http.set_payload_max_length(config.max_body_bytes);
    http.set_read_timeout(io);
    http.set_write_timeout(io);
    // What the Keep-Alive header announces; FrontServer closes idle connections itself.
    http.set_keep_alive_timeout(
        static_cast<time_t>(std::max(1.0, std::ceil(config.keep_alive_timeout))));
    http.set_keep_alive_max_count(10000);  // requests per connection (cpp-httplib's default: 5)

    http.set_pre_routing_handler([this](const Request& req, Response& res) {
      t_request = RequestScope{SteadyClock::now(), "unmatched"};
      detail::streamed_bytes() = 0;
      const std::string route = match_route_path(req.path);
      if (!route.empty()) t_request.route = route;
      if (auth.enabled() && detail::BearerAuth::protects(req.path)) {
        const auto verdict = auth.check(req.get_header_value("Authorization"));
        if (verdict != detail::BearerAuth::Verdict::allowed) {
          // The body (if any) is not read: close the connection after the answer.
          if (req.has_header("Content-Length") || req.has_header("Transfer-Encoding")) {
            res.set_header("Connection", "close");
          }
          const bool missing = verdict == detail::BearerAuth::Verdict::missing;
          detail::send_error(
              res, missing ? ApiError(401, "unauthorized",
                                      "this route needs an `Authorization: Bearer <token>` header",
                                      "header:Authorization",
                                      {{"WWW-Authenticate", "Bearer realm=\"ehatune\""}})
                           : ApiError(403, "forbidden", "the bearer token is not valid here",
                                      "header:Authorization",
                                      {{"WWW-Authenticate",
                                        "Bearer realm=\"ehatune\", error=\"invalid_token\""}}));
          return httplib::Server::HandlerResponse::Handled;
        }
      }
      const bool routed = kRoutedMethods.contains(req.method);
      const bool unframed_body =
          kBodyMethods.contains(req.method) && !req.has_header("Content-Length") &&
          req.get_header_value("Transfer-Encoding").find("chunked") == std::string::npos;
      if (!routed || unframed_body) {
        // cpp-httplib would answer TRACE or CONNECT with 400, and read a body without a length
        // until the client closes: answer here and close.
        res.set_header("Connection", "close");
        const std::vector<std::string> allowed = allowed_methods(route);
        if (route.empty()) {
          detail::send_error(res, error_for_status(req, 404, config.max_body_bytes));
        } else if (std::find(allowed.begin(), allowed.end(), req.method) == allowed.end()) {
          detail::send_error(res, method_not_allowed(req.method, route));
        } else {
          detail::send_error(
              res, ApiError(411, "length_required", "a request body needs a Content-Length header",
                            "header:Content-Length"));
        }
        return httplib::Server::HandlerResponse::Handled;
      }
      return httplib::Server::HandlerResponse::Unhandled;
    });

    http.set_error_handler([this](const Request& req, Response& res) {
      if (res.body.empty()) {
        detail::send_error(res, error_for_status(req, res.status, config.max_body_bytes));
      }
    });

    http.set_exception_handler([](const Request&, Response& res, std::exception_ptr error) {
      std::string what = "unknown exception";
      try {
        std::rethrow_exception(error);
      } catch (const std::exception& e) {
        what = e.what();
      } catch (...) {
      }
      detail::send_error(res, ApiError(500, "internal_error", "internal error: " + what));
    });

    http.set_logger([this](const Request& req, const Response& res) {
      double seconds = 0.0;
      if (t_request.start) {
        seconds = std::chrono::duration<double>(SteadyClock::now() - *t_request.start).count();
      }
      const std::string route = t_request.start ? t_request.route : "unmatched";
      t_request = RequestScope{};
      metrics.observe(req.method, route, res.status, seconds);
      AccessLogEntry entry;
      entry.time = std::chrono::system_clock::now();
      entry.method = req.method;
      entry.path = req.path;
      entry.route = route;
      entry.status = res.status;
      entry.duration_ms = seconds * 1000.0;
      entry.bytes = res.body.size() + detail::streamed_bytes();
      detail::streamed_bytes() = 0;
      entry.remote = req.remote_addr;
      access_log.write(entry);
    });
  }

  /// Wraps a handler: bad requests become their error answers; anything else goes on to the
  /// exception handler (500).
  template <class Handler>
  auto guarded(Handler handler) {
    const std::string retry = std::to_string(config.retry_after_seconds);
    return [handler, retry](const Request& req, Response& res, auto&&... reader) {
      try {
        handler(req, res, reader...);
      } catch (const ApiError& e) {
        detail::send_error(res, e);
      } catch (const wire::SpecError& e) {
        detail::send_error(res, ApiError(400, e.code(), e.what(), e.path()));
      } catch (const StoreError& e) {
        // The job database cannot do it (full, read-only, corrupt, busy): nothing was changed.
        detail::send_error(
            res, ApiError(503, "store_unavailable", e.what(), "", {{"Retry-After", retry}}));
      }
    };
  }

  void register_routes() {
    using detail::Api;
    using Plain = void (Api::*)(const Request&, Response&);
    using WithBody = void (Api::*)(const Request&, Response&, const httplib::ContentReader&);
    const auto plain = [this](Plain method) -> httplib::Server::Handler {
      return guarded(
          [this, method](const Request& req, Response& res) { (api.*method)(req, res); });
    };
    const auto with_body = [this](WithBody method) -> httplib::Server::HandlerWithContentReader {
      return guarded(
          [this, method](const Request& req, Response& res, const httplib::ContentReader& reader) {
            (api.*method)(req, res, reader);
          });
    };

    for (const Route& r : routes()) {
      const std::string pattern = path_pattern(r.path);
      switch (r.operation) {
        case Operation::create_job:
          http.Post(pattern, with_body(&Api::create_job));
          break;
        case Operation::list_jobs:
          http.Get(pattern, plain(&Api::list_jobs));
          break;
        case Operation::get_job:
          http.Get(pattern, plain(&Api::get_job));
          break;
        case Operation::cancel_job:
          http.Delete(pattern, plain(&Api::cancel_job));
          break;
        case Operation::job_history:
          http.Get(pattern, plain(&Api::job_history));
          break;
        case Operation::job_result:
          http.Get(pattern, plain(&Api::job_result));
          break;
        case Operation::job_events:
          http.Get(pattern, plain(&Api::job_events));
          break;
        case Operation::simulate:
          http.Post(pattern, with_body(&Api::simulate));
          break;
        case Operation::ziegler_nichols:
          http.Post(pattern, with_body(&Api::ziegler_nichols));
          break;
        case Operation::healthz:
          http.Get(pattern, plain(&Api::healthz));
          break;
        case Operation::readyz:
          http.Get(pattern, plain(&Api::readyz));
          break;
        case Operation::metrics:
          http.Get(pattern, plain(&Api::metrics));
          break;
        case Operation::openapi:
          http.Get(pattern, plain(&Api::openapi));
          break;
        case Operation::default_spec:
          http.Get(pattern, plain(&Api::default_spec));
          break;
        case Operation::dashboard:
          http.Get(pattern, plain(&Api::dashboard));
          http.Get(std::string(kUiAssetPrefix) + "(.+)", plain(&Api::dashboard));
          break;
      }
    }

    // Every other routed method on a known path: 405 with Allow. Bodies are drained (within the
    // size limit) so the connection stays usable.
    for (const std::string& path : route_paths()) {
      const std::vector<std::string> allowed = allowed_methods(path);
      const std::string pattern = path_pattern(path);
      const auto refuse = [path](const Request& req, Response& res) {
        detail::send_error(res, method_not_allowed(req.method, path));
      };
      const std::size_t limit = config.max_body_bytes;
      const auto refuse_body = [path, limit](const Request& req, Response& res,
                                             const httplib::ContentReader& reader) {
        std::size_t size = 0;
        if (!reader([&](const char*, std::size_t n) { return (size += n) <= limit; })) {
          res.set_header("Connection", "close");
        }
        detail::send_error(res, method_not_allowed(req.method, path));
      };
      const auto missing = [&](const char* method) {
        return std::find(allowed.begin(), allowed.end(), method) == allowed.end();
      };
      if (missing("GET")) http.Get(pattern, refuse);  // HEAD too
      if (missing("POST")) http.Post(pattern, refuse_body);
      if (missing("DELETE")) http.Delete(pattern, refuse_body);
      http.Put(pattern, refuse_body);
      http.Patch(pattern, refuse_body);
      http.Options(pattern, refuse);
    }
  }
};

Service::Service(ServerConfig config, ServiceOptions options)
    : impl_(std::make_unique<Impl>(std::move(config), std::move(options))) {}

Service::~Service() {
  shutdown();
}

int Service::bind() {
  Impl& s = *impl_;
  if (s.config.port == 0) {
    s.port = s.http.bind_to_any_port(s.config.host);
  } else {
    s.port = s.http.bind_to_port(s.config.host, s.config.port) ? s.config.port : -1;
  }
  // cpp-httplib listens with a backlog of 5: a burst of clients would wait for SYN retries.
  if (s.port > 0) s.http.widen_backlog(1024);
  if (s.port <= 0) {
    throw std::runtime_error("cannot listen on " + s.config.host + ":" +
                             std::to_string(s.config.port));
  }
  return s.port;
}

void Service::listen() {
  Impl& s = *impl_;
  s.listening = true;
  if (!s.stopping) s.http.listen_after_bind();
  s.access_log.flush();  // every request answered is in the log once listen() returns
  s.listening = false;
}

JobManager::ShutdownReport Service::shutdown() {
  Impl& s = *impl_;
  const std::lock_guard lock(s.shutdown_mutex);
  if (s.shut_down) return {};
  s.stopping = true;
  // 1. Refuse new jobs, cancel queued and running ones (they end within one iteration).
  s.shutdown_report = s.jobs.begin_shutdown();
  s.sync_cancel.cancel();
  s.sync.stop();
  // 2. Event streams send their final `stopping` event and end (they wake at the manager's
  //    change above); idle keep-alive connections close now.
  s.http.wake_all();
  for (int i = 0; i < 200 && s.open_streams.load() > 0; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  // 3. Close the listener. listen() returns once the requests in flight are answered.
  //    listen() may not have started its loop yet.
  if (s.listening) {
    for (int i = 0; i < 200 && s.listening && !s.http.is_running(); ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
  }
  s.http.stop();
  // 4. Wait for the runners.
  s.jobs.join();
  s.shut_down = true;
  return s.shutdown_report;
}

int Service::port() const {
  return impl_->port;
}
const ServerConfig& Service::config() const {
  return impl_->config;
}
JobManager& Service::jobs() {
  return impl_->jobs;
}

void Service::replace_auth_tokens(std::vector<std::string> tokens) {
  impl_->auth.replace(std::move(tokens));
}

}  // namespace ehatune::server
