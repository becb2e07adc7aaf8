#pragma once
/// @file client.hpp
/// ehatune::client — a C++ client of the tuning service (`ehatune serve`, README.md "HTTP API")
/// over cpp-httplib. Every call returns a Result: the typed answer, or a ClientError saying whether
/// the server could not be reached (transport), answered an error (http: its code, message and JSON
/// path), answered nonsense (protocol), or did not answer in time (timeout).
///
/// Each call is bounded by ClientOptions::timeout, retries included: connection failures and
/// answers 429 and 503 are retried with exponential backoff (honouring Retry-After) up to
/// RetryPolicy::max_attempts, and never past the deadline. Every request the client sends is
/// safe to repeat: submissions carry an Idempotency-Key, so a retried submit never makes a
/// second job.
///
/// A Client holds only settings; it is cheap to copy and safe to use from several threads at
/// once (each request opens its own connection).
///
///     ehatune::client::Client c("http://127.0.0.1:8080");
///     auto job = c.submit(spec);
///     if (!job) { std::cerr << job.error().describe() << "\n"; return 1; }
///     auto done = c.wait(job->id, [](const IterationProgress& p) { ... });
///     auto result = c.result(job->id);

#include <chrono>
#include <cstddef>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "ehatune/client/result.hpp"
#include "ehatune/client/types.hpp"

namespace ehatune::client {

namespace detail {
struct ClientSettings;
}  // namespace detail

/// Bounded retries with exponential backoff.
struct RetryPolicy {
  int max_attempts = 4;                            ///< requests per call, the first included (>= 1)
  std::chrono::milliseconds initial_backoff{200};  ///< before the first retry
  double backoff_multiplier = 2.0;                 ///< each further retry waits this much longer
  std::chrono::milliseconds max_backoff{5000};     ///< cap of one wait
  /// A Retry-After longer than this (or than what is left of the call's timeout) is not waited
  /// for: the call returns the answer (429/503) as its error at once.
  std::chrono::milliseconds max_retry_after{30000};
  /// Each backoff is shortened by a random fraction in [0, jitter) so that many clients do not
  /// retry in step (0: exactly the schedule above). Retry-After is honoured exactly.
  double jitter = 0.2;
};

struct ClientOptions {
  /// Deadline of each call, all its attempts and waits included (wait() has its own).
  std::chrono::milliseconds timeout{30000};
  /// Deadline of each TCP connect (within `timeout`).
  std::chrono::milliseconds connect_timeout{5000};
  RetryPolicy retry{};
  /// Sent as `Authorization: Bearer <token>` when not empty.
  std::string bearer_token;
  /// PEM file of the CA certificates an https server's certificate is checked against; empty:
  /// the system's CA store.
  std::string ca_file;
  std::string user_agent = "ehatune-client/0.1.0";
};

struct SubmitOptions {
  /// Sent as Idempotency-Key: a retried submit with the same key returns the same job. Empty: a
  /// random key per submit() call (so the call's own retries are safe).
  std::string idempotency_key;
};

/// How wait() follows a job.
struct WaitOptions {
  /// Called once per iteration, in order, each iteration exactly once (also those that ran before
  /// wait() was called, from `since` on). Runs on the calling thread.
  std::function<void(const IterationProgress&)> on_progress;
  /// Overall deadline; on expiry wait() returns a `timeout` error (the job goes on).
  std::chrono::milliseconds timeout{std::chrono::hours(24 * 365)};
  /// Only iterations after this one are reported.
  std::size_t since = 0;
  /// Follow `/v1/jobs/{id}/events` (server-sent events); false: poll the history only. When the
  /// stream is unavailable or breaks, wait() polls from where the stream stopped.
  bool use_events = true;
  /// Time between two history polls.
  std::chrono::milliseconds poll_interval{250};
  /// A stream silent for this long is taken as broken (the server sends a keep-alive every 15 s).
  std::chrono::milliseconds stream_idle_timeout{20000};
  /// Polled every 50 ms, from another thread while the stream is open: true makes wait() return
  /// an `interrupted` error soon after (the job goes on). Must be thread-safe (e.g. read an
  /// atomic).
  std::function<bool()> should_stop;
  /// Told why wait() left the event stream for polling (for logs and tests).
  std::function<void(const std::string& reason)> on_fallback;
};

class Client {
 public:
  /// `url` is `http://HOST[:PORT][/PREFIX]` (or https). Throws std::invalid_argument when it is
  /// not such a URL — a configuration error, found before any request.
  explicit Client(const std::string& url, ClientOptions options = {});

  [[nodiscard]] const std::string& url() const;
  [[nodiscard]] const ClientOptions& options() const;

  // --- jobs ------------------------------------------------------------------------------------
  /// `POST /v1/jobs` with a spec document (README.md "Job spec"; e.g. read from a file, or built
  /// as JSON; code that links the engine writes a JobSpec with wire::to_json): the new job (or,
  /// for a reused Idempotency-Key, the existing one). The server validates it: a bad spec is an
  /// `http` 400 error naming its path.
  Result<JobInfo> submit(const nlohmann::json& spec, const SubmitOptions& options = {}) const;
  /// `GET /v1/jobs/{id}`.
  Result<JobInfo> get(const std::string& id) const;
  /// `GET /v1/jobs`: one page, newest first.
  Result<JobPage> list(const ListQuery& query = {}) const;
  /// `GET /v1/jobs/{id}/history?since=N`: the iterations after N.
  Result<History> history(const std::string& id, std::size_t since = 0) const;
  /// `GET /v1/jobs/{id}/result`: an `http` 409 error (`job_not_finished`, `no_result`) until the
  /// job has finished with a result.
  Result<TuningResult> result(const std::string& id) const;
  /// `DELETE /v1/jobs/{id}`: the job, cancelled (was queued) or stopping (running). An `http` 409
  /// `job_finished` error when it already succeeded or failed.
  Result<JobInfo> cancel(const std::string& id) const;

  /// Follows the job until it finishes and returns it as it ended (succeeded, failed or
  /// cancelled — all values, not errors), calling `on_progress` with each iteration.
  Result<JobInfo> wait(const std::string& id,
                       std::function<void(const IterationProgress&)> on_progress = {},
                       std::chrono::milliseconds timeout = std::chrono::hours(24 * 365)) const;
  Result<JobInfo> wait(const std::string& id, const WaitOptions& options) const;

  // --- synchronous runs ------------------------------------------------------------------------
  /// `POST /v1/simulate`: one closed-loop run of the spec's controller. A simulation that fails
  /// (diverged, stroke_limit) is a value with that status, not an error.
  Result<SimulationResult> simulate(const nlohmann::json& spec) const;
  /// `POST /v1/ziegler-nichols`: the experiment on the spec's rig (`found` false is a value).
  Result<ZieglerNichols> ziegler_nichols(const nlohmann::json& spec) const;

  // --- operations ------------------------------------------------------------------------------
  /// `GET /readyz`: `{"status": "ready"}`, or an `http` 503 error while the server shuts down.
  /// Not retried (one attempt), so it answers at once whether the service is up.
  Result<nlohmann::json> ready() const;

  /// Any request of the API, with the same timeout, retries and error mapping: the answer's JSON
  /// (null for an empty body). `body` is sent as application/json when not null.
  Result<nlohmann::json> request(const std::string& method, const std::string& path,
                                 const nlohmann::json& body = nullptr) const;

 private:
  std::shared_ptr<const detail::ClientSettings> settings_;
};

}  // namespace ehatune::client
