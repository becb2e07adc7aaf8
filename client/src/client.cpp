#include "ehatune/client/client.hpp"

#include <algorithm>
#include <atomic>
#include <cctype>
#include <charconv>
#include <cmath>
#include <condition_variable>
#include <fstream>
#include <mutex>
#include <random>
#include <regex>
#include <stdexcept>
#include <thread>

#include <httplib.h>
#include "ehatune/client/sse.hpp"

namespace ehatune::client {

using nlohmann::json;
using Clock = std::chrono::steady_clock;
using std::chrono::milliseconds;

// ---------------------------------------------------------------------------------------------
// errors

std::string_view to_string(ErrorKind kind) {
  switch (kind) {
    case ErrorKind::transport:
      return "transport";
    case ErrorKind::http:
      return "http";
    case ErrorKind::protocol:
      return "protocol";
    case ErrorKind::timeout:
      return "timeout";
    case ErrorKind::interrupted:
      return "interrupted";
  }
  return "unknown";
}

std::string ClientError::describe() const {
  std::string out;
  switch (kind) {
    case ErrorKind::http:
      out = "HTTP " + std::to_string(http_status);
      if (!code.empty()) out += " " + code;
      if (!path.empty()) out += " at " + path;
      break;
    case ErrorKind::transport:
      out = "transport error";
      if (!code.empty()) out += " (" + code + ")";
      break;
    default:
      out = std::string(to_string(kind));
      if (http_status != 0) out += " (HTTP " + std::to_string(http_status) + ")";
      break;
  }
  if (!message.empty()) out += ": " + message;
  if (attempts > 1) out += " [" + std::to_string(attempts) + " attempts]";
  return out;
}

// ---------------------------------------------------------------------------------------------
// settings

struct detail::ClientSettings {
  std::string url;     ///< as normalised: scheme://host[:port][/prefix]
  std::string origin;  ///< scheme://host[:port], what httplib::Client takes
  std::string prefix;  ///< "" or "/something", prepended to every path
  ClientOptions options;
};

namespace {

std::string transport_code(httplib::Error error) {
  switch (error) {
    case httplib::Error::Success:
      return "success";
    case httplib::Error::Unknown:
      return "unknown";
    case httplib::Error::Connection:
      return "connection";
    case httplib::Error::BindIPAddress:
      return "bind_ip_address";
    case httplib::Error::Read:
      return "read";
    case httplib::Error::Write:
      return "write";
    case httplib::Error::ExceedRedirectCount:
      return "too_many_redirects";
    case httplib::Error::Canceled:
      return "canceled";
    case httplib::Error::SSLConnection:
      return "ssl_connection";
    case httplib::Error::SSLLoadingCerts:
      return "ssl_loading_certs";
    case httplib::Error::SSLServerVerification:
      return "ssl_server_verification";
    case httplib::Error::UnsupportedMultipartBoundaryChars:
      return "multipart_boundary";
    case httplib::Error::Compression:
      return "compression";
    case httplib::Error::ConnectionTimeout:
      return "connection_timeout";
  }
  return "unknown";
}

std::string transport_text(httplib::Error error) {
  switch (error) {
    case httplib::Error::Connection:
      return "could not connect (nothing listening, or the host is unreachable)";
    case httplib::Error::ConnectionTimeout:
      return "the connection attempt timed out";
    case httplib::Error::Read:
      return "the connection broke or timed out while reading the answer";
    case httplib::Error::Write:
      return "the connection broke while sending the request";
    case httplib::Error::SSLConnection:
      return "the TLS handshake failed";
    case httplib::Error::SSLServerVerification:
      return "the server's TLS certificate could not be verified";
    default:
      return httplib::to_string(error);
  }
}

/// Failures where the request may not have reached the server, or the connection broke: safe to
/// repeat, since every request this client sends is idempotent.
bool retryable(httplib::Error error) {
  return error == httplib::Error::Connection || error == httplib::Error::ConnectionTimeout ||
         error == httplib::Error::Read || error == httplib::Error::Write;
}

bool retryable_status(int status) {
  return status == 429 || status == 503;
}

/// Retry-After as delta-seconds (an HTTP date is not honoured: the backoff applies).
std::optional<int> retry_after(const httplib::Headers& headers) {
  const auto it = headers.find("Retry-After");
  if (it == headers.end()) return std::nullopt;
  const std::string& v = it->second;
  int seconds = 0;
  const auto [ptr, ec] = std::from_chars(v.data(), v.data() + v.size(), seconds);
  if (ec != std::errc() || ptr != v.data() + v.size() || seconds < 0) return std::nullopt;
  return seconds;
}

std::string random_key() {
  std::random_device device;
  std::mt19937_64 rng((static_cast<std::uint64_t>(device()) << 32) ^ device());
  static constexpr char kHex[] = "0123456789abcdef";
  std::string key = "ehatune-";
  for (int i = 0; i < 32; ++i) key += kHex[rng() % 16];
  return key;
}

/// Percent-encodes a path segment (everything but RFC 3986 unreserved characters).
std::string encode_segment(const std::string& s) {
  static constexpr char kHex[] = "0123456789ABCDEF";
  std::string out;
  for (const unsigned char ch : s) {
    if (std::isalnum(ch) || ch == '-' || ch == '.' || ch == '_' || ch == '~') {
      out += static_cast<char>(ch);
    } else {
      out += '%';
      out += kHex[ch >> 4];
      out += kHex[ch & 15];
    }
  }
  return out;
}

std::string job_path(const std::string& id) {
  return "/v1/jobs/" + encode_segment(id);
}

double seconds(Clock::duration d) {
  return std::chrono::duration<double>(d).count();
}

std::string seconds_text(Clock::duration d) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3g s", seconds(d));
  return buf;
}

ClientError make_error(ErrorKind kind, std::string code, std::string message) {
  ClientError e;
  e.kind = kind;
  e.code = std::move(code);
  e.message = std::move(message);
  return e;
}

/// The error of an HTTP answer: the API's `{"error": {code, message, path}}`, or the status.
ClientError http_error(int status, const std::string& body, const httplib::Headers& headers) {
  ClientError e;
  e.kind = ErrorKind::http;
  e.http_status = status;
  e.retry_after_seconds = retry_after(headers);
  try {
    const ErrorInfo err = error_from_json(json::parse(body));
    e.code = err.code;
    e.message = err.message;
    e.path = err.path;
  } catch (const std::exception&) {  // not JSON, or not the API's error document
    e.code = "http_" + std::to_string(status);
    e.message = body.substr(0, 200);
  }
  if (e.code.empty()) e.code = "http_" + std::to_string(status);
  return e;
}

/// One HTTP exchange's outcome.
struct Answer {
  int status = 0;
  std::string body;
  httplib::Headers headers;
  int attempts = 1;  ///< requests sent to get it
};

ClientError answer_error(const Answer& a) {
  ClientError e = http_error(a.status, a.body, a.headers);
  e.attempts = a.attempts;
  return e;
}

struct Request {
  std::string method;
  std::string path;  ///< with the query, without the prefix
  std::optional<std::string> body;
  httplib::Headers headers;
  int max_attempts = 0;  ///< 0: the policy's
};

/// The per-attempt time limits, within what is left before `deadline`.
void apply_timeouts(httplib::Client& http, const ClientOptions& o, Clock::duration left) {
  const auto left_us = std::max<std::int64_t>(
      1000, std::chrono::duration_cast<std::chrono::microseconds>(left).count());
  const auto connect_us = std::min<std::int64_t>(
      left_us, std::chrono::duration_cast<std::chrono::microseconds>(o.connect_timeout).count());
  http.set_connection_timeout(std::chrono::microseconds(connect_us));
  http.set_read_timeout(std::chrono::microseconds(left_us));
  http.set_write_timeout(std::chrono::microseconds(left_us));
}

void configure(httplib::Client& http, const ClientOptions& o) {
  http.set_keep_alive(false);
  http.set_tcp_nodelay(true);  // no Nagle delay between a request's header and body writes
  // https: the server's certificate is checked against ca_file, or the system's CA store.
  http.enable_server_certificate_verification(true);
  if (!o.ca_file.empty()) http.set_ca_cert_path(o.ca_file);
  http.set_follow_location(false);
  http.set_decompress(true);
  if (!o.bearer_token.empty()) http.set_bearer_token_auth(o.bearer_token);
}

using Settings = detail::ClientSettings;

/// Sends a request with the retry policy, within `deadline`. An HTTP answer of any status is a
/// value; only transport failures and the deadline are errors here.
Result<Answer> exchange(const Settings& s, const Request& req, Clock::time_point deadline) {
  const ClientOptions& o = s.options;
  const RetryPolicy& policy = o.retry;
  const int max_attempts =
      std::max(1, req.max_attempts > 0 ? req.max_attempts : policy.max_attempts);
  const auto start = Clock::now();
  std::mt19937_64 jitter_rng(std::random_device{}());
  httplib::Headers headers = req.headers;
  headers.emplace("Accept", "application/json");
  headers.emplace("User-Agent", o.user_agent);

  ClientError last;
  for (int attempt = 1;; ++attempt) {
    const auto now = Clock::now();
    if (now >= deadline) {
      ClientError e = attempt == 1
                          ? make_error(ErrorKind::timeout, "timeout",
                                       "no time left to send " + req.method + " " + req.path)
                          : last;
      if (attempt > 1 && e.kind == ErrorKind::transport) {
        e.message += " (gave up at the call's deadline)";
      }
      e.attempts = attempt - 1;
      return e;
    }
    httplib::Client http(s.origin);
    configure(http, o);
    apply_timeouts(http, o, deadline - now);
    const std::string path = s.prefix + req.path;
    httplib::Result r = [&] {
      if (req.method == "GET") return http.Get(path, headers);
      if (req.method == "DELETE") return http.Delete(path, headers);
      if (req.method == "POST") {
        return http.Post(path, headers, req.body.value_or(""), "application/json");
      }
      return httplib::Result(nullptr, httplib::Error::Unknown);
    }();

    std::optional<milliseconds> wait_for;
    if (r) {
      Answer a{r->status, r->body, r->headers, attempt};
      if (!retryable_status(a.status)) return a;
      last = http_error(a.status, a.body, a.headers);
      if (last.retry_after_seconds) {
        const milliseconds ra(static_cast<std::int64_t>(*last.retry_after_seconds) * 1000);
        if (ra > policy.max_retry_after) {
          last.attempts = attempt;
          return last;  // not worth waiting for: the caller decides
        }
        wait_for = ra;
      }
    } else {
      const httplib::Error err = r.error();
      const bool out_of_time = Clock::now() >= deadline - milliseconds(2);
      if (out_of_time && (err == httplib::Error::Read || err == httplib::Error::ConnectionTimeout ||
                          err == httplib::Error::Write || err == httplib::Error::Connection)) {
        ClientError e = make_error(ErrorKind::timeout, "timeout",
                                   "no answer from " + s.url + " to " + req.method + " " +
                                       req.path + " within " + seconds_text(deadline - start));
        e.attempts = attempt;
        return e;
      }
      last = make_error(ErrorKind::transport, transport_code(err),
                        "cannot reach " + s.url + " (" + req.method + " " + req.path +
                            "): " + transport_text(err));
      if (!retryable(err)) {
        last.attempts = attempt;
        return last;
      }
    }
    last.attempts = attempt;
    if (attempt >= max_attempts) return last;
    if (!wait_for) {
      double backoff = static_cast<double>(policy.initial_backoff.count()) *
                       std::pow(policy.backoff_multiplier, attempt - 1);
      backoff = std::min(backoff, static_cast<double>(policy.max_backoff.count()));
      if (policy.jitter > 0) {
        std::uniform_real_distribution<double> u(0.0, std::min(1.0, policy.jitter));
        backoff *= 1.0 - u(jitter_rng);
      }
      wait_for = milliseconds(static_cast<std::int64_t>(backoff));
    }
    if (Clock::now() + *wait_for >= deadline) {
      // Waiting would cross the deadline: the last failure is the answer.
      return last;
    }
    std::this_thread::sleep_for(*wait_for);
  }
}

/// Sends, then maps the answer: `expected` statuses parse as JSON; any other is an http error.
Result<json> call(const Settings& s, const Request& req, std::initializer_list<int> expected) {
  const auto deadline = Clock::now() + s.options.timeout;
  Result<Answer> a = exchange(s, req, deadline);
  if (!a) return a.error();
  const Answer& answer = a.value();
  if (std::find(expected.begin(), expected.end(), answer.status) == expected.end()) {
    if (answer.status >= 200 && answer.status < 300) {
      ClientError e = make_error(ErrorKind::protocol, "unexpected_status",
                                 "unexpected status " + std::to_string(answer.status) + " for " +
                                     req.method + " " + req.path);
      e.http_status = answer.status;
      return e;
    }
    return answer_error(answer);
  }
  if (answer.body.empty()) return json(nullptr);
  try {
    return json::parse(answer.body);
  } catch (const json::exception& ex) {
    ClientError e =
        make_error(ErrorKind::protocol, "bad_json",
                   "the answer to " + req.method + " " + req.path + " is not JSON: " + ex.what());
    e.http_status = answer.status;
    return e;
  }
}

/// call() then a parser; a ProtocolError becomes a `protocol` error.
template <class T, class Parse>
Result<T> typed(const Settings& s, const Request& req, std::initializer_list<int> expected,
                Parse parse) {
  Result<json> j = call(s, req, expected);
  if (!j) return j.error();
  try {
    return parse(j.value());
  } catch (const ProtocolError& ex) {
    ClientError e = make_error(ErrorKind::protocol, "unexpected_document",
                               "the answer to " + req.method + " " + req.path +
                                   " is not what the API describes: " + ex.what());
    e.path = ex.path();
    return e;
  }
}

Request post(const std::string& path, const json& body) {
  Request r;
  r.method = "POST";
  r.path = path;
  r.body = body.dump(-1, ' ', false, json::error_handler_t::replace);
  return r;
}

Request get_request(const std::string& path) {
  Request r;
  r.method = "GET";
  r.path = path;
  return r;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// construction

Client::Client(const std::string& url, ClientOptions options) {
  static const std::regex kUrl(
      R"(^(https?)://(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9._~%-]+)(?::([0-9]{1,5}))?(/[^?#]*)?$)");
  std::smatch m;
  if (!std::regex_match(url, m, kUrl)) {
    throw std::invalid_argument("not a service URL (expected http[s]://HOST[:PORT]): \"" + url +
                                "\"");
  }
  if (m[3].matched && (std::stoi(m[3].str()) < 1 || std::stoi(m[3].str()) > 65535)) {
    throw std::invalid_argument("port out of range in \"" + url + "\"");
  }
  if (options.timeout <= milliseconds(0)) {
    throw std::invalid_argument("the client timeout must be positive");
  }
  if (!options.ca_file.empty() && !std::ifstream(options.ca_file)) {
    throw std::invalid_argument("CA file " + options.ca_file + ": cannot be read");
  }
  auto s = std::make_shared<detail::ClientSettings>();
  s->origin = m[1].str() + "://" + m[2].str() + (m[3].matched ? ":" + m[3].str() : "");
  s->prefix = m[4].matched ? m[4].str() : "";
  while (!s->prefix.empty() && s->prefix.back() == '/') s->prefix.pop_back();
  s->url = s->origin + s->prefix;
  s->options = std::move(options);
  settings_ = std::move(s);
}

const std::string& Client::url() const {
  return settings_->url;
}
const ClientOptions& Client::options() const {
  return settings_->options;
}

// ---------------------------------------------------------------------------------------------
// jobs

Result<JobInfo> Client::submit(const json& spec, const SubmitOptions& options) const {
  Request r = post("/v1/jobs", spec);
  r.headers.emplace("Idempotency-Key",
                    options.idempotency_key.empty() ? random_key() : options.idempotency_key);
  return typed<JobInfo>(*settings_, r, {200, 201}, job_info_from_json);
}

Result<JobInfo> Client::get(const std::string& id) const {
  return typed<JobInfo>(*settings_, get_request(job_path(id)), {200}, job_info_from_json);
}

Result<JobPage> Client::list(const ListQuery& query) const {
  std::string path = "/v1/jobs?limit=" + std::to_string(query.limit);
  if (query.status) path += "&status=" + std::string(to_string(*query.status));
  if (query.cursor) path += "&cursor=" + encode_segment(*query.cursor);
  return typed<JobPage>(*settings_, get_request(path), {200}, job_page_from_json);
}

Result<History> Client::history(const std::string& id, std::size_t since) const {
  return typed<History>(*settings_,
                        get_request(job_path(id) + "/history?since=" + std::to_string(since)),
                        {200}, history_from_json);
}

Result<TuningResult> Client::result(const std::string& id) const {
  return typed<TuningResult>(*settings_, get_request(job_path(id) + "/result"), {200},
                             tuning_result_from_json);
}

Result<JobInfo> Client::cancel(const std::string& id) const {
  Request r;
  r.method = "DELETE";
  r.path = job_path(id);
  return typed<JobInfo>(*settings_, r, {200, 202}, job_info_from_json);
}

// ---------------------------------------------------------------------------------------------
// synchronous runs

Result<SimulationResult> Client::simulate(const json& spec) const {
  return typed<SimulationResult>(*settings_, post("/v1/simulate", spec), {200},
                                 simulation_from_json);
}

Result<ZieglerNichols> Client::ziegler_nichols(const json& spec) const {
  return typed<ZieglerNichols>(*settings_, post("/v1/ziegler-nichols", spec), {200},
                               ziegler_nichols_from_json);
}

Result<json> Client::ready() const {
  Request r = get_request("/readyz");
  r.max_attempts = 1;
  return call(*settings_, r, {200});
}

Result<json> Client::request(const std::string& method, const std::string& path,
                             const json& body) const {
  Request r;
  r.method = method;
  r.path = path;
  if (!body.is_null()) r.body = body.dump(-1, ' ', false, json::error_handler_t::replace);
  if (method != "GET" && method != "POST" && method != "DELETE") {
    return make_error(ErrorKind::protocol, "unsupported_method",
                      "the client sends GET, POST and DELETE, not " + method);
  }
  return call(*settings_, r, {200, 201, 202});
}

// ---------------------------------------------------------------------------------------------
// wait

namespace {

/// Follows a job: the event stream first, then history polls.
class Follower {
 public:
  Follower(const Settings& s, std::string id, const WaitOptions& o)
      : s_(s), id_(std::move(id)), o_(o), since_(o.since), deadline_(Clock::now() + o.timeout) {}

  Result<JobInfo> run() {
    Result<JobInfo> first = get_job();
    if (!first) return first;
    total_ = first->progress.iterations;
    if (auto stop = stopped()) return *stop;
    if (o_.use_events) {
      std::optional<Result<JobInfo>> streamed = stream();
      if (streamed) return std::move(*streamed);
    }
    return poll();
  }

 private:
  /// The call deadline: the client's timeout, within the wait's.
  [[nodiscard]] Clock::time_point call_deadline() const {
    return std::min(deadline_, Clock::now() + s_.options.timeout);
  }

  Result<JobInfo> get_job() const {
    Result<Answer> a = exchange(s_, get_request(job_path(id_)), call_deadline());
    if (!a) return wait_error(a.error());
    if (a->status != 200) return answer_error(*a);
    try {
      return job_info_from_json(json::parse(a->body));
    } catch (const std::exception& ex) {
      return make_error(
          ErrorKind::protocol, "unexpected_document",
          std::string("the job document is not what the API describes: ") + ex.what());
    }
  }

  /// A call's timeout at the wait's deadline is the wait's timeout.
  ClientError wait_error(ClientError e) const {
    if (e.kind == ErrorKind::timeout && Clock::now() >= deadline_ - milliseconds(5)) {
      return timed_out();
    }
    return e;
  }

  [[nodiscard]] ClientError timed_out() const {
    return make_error(ErrorKind::timeout, "wait_timeout",
                      id_ + " has not finished within " +
                          seconds_text(std::chrono::duration_cast<Clock::duration>(o_.timeout)) +
                          " (it goes on; wait again to follow it)");
  }

  std::optional<ClientError> stopped() const {
    if (o_.should_stop && o_.should_stop()) {
      return make_error(ErrorKind::interrupted, "interrupted",
                        "stopped following " + id_ + " (it goes on)");
    }
    if (Clock::now() >= deadline_) return timed_out();
    return std::nullopt;
  }

  void deliver(IterationProgress p) {
    if (p.iteration <= since_) return;
    since_ = p.iteration;
    p.total_iterations = total_;
    if (o_.on_progress) o_.on_progress(p);
  }

  void fallback(const std::string& reason) const {
    if (o_.on_fallback) o_.on_fallback(reason);
  }

  /// The final job once it has ended: a fresh GET (with the spec), else `end_event`'s document.
  Result<JobInfo> final_job(const std::optional<json>& end_event) const {
    Result<JobInfo> job = get_job();
    if (job && job->finished()) return job;
    if (end_event) {
      try {
        return job_info_from_json(*end_event);
      } catch (const ProtocolError&) {
      }
    }
    return job;
  }

  /// Follows the event stream. A value when the job ended (or the wait is over); nullopt to
  /// go on polling.
  std::optional<Result<JobInfo>> stream() {
    httplib::Client http(s_.origin);
    configure(http, s_.options);
    const auto left = deadline_ - Clock::now();
    apply_timeouts(http, s_.options, left);
    http.set_read_timeout(std::min<Clock::duration>(
        left + milliseconds(1000),
        std::chrono::duration_cast<Clock::duration>(o_.stream_idle_timeout)));

    // The watchdog ends the stream at the deadline or when asked to stop: stop() shuts the
    // socket down from this other thread (it keeps trying until the request has returned).
    std::mutex mutex;
    std::condition_variable cv;
    bool request_done = false;
    std::atomic<int> reason{0};  // 1 deadline, 2 should_stop
    std::thread watchdog([&] {
      std::unique_lock lock(mutex);
      while (!request_done) {
        if (reason == 0) {
          if (Clock::now() >= deadline_) {
            reason = 1;
          } else if (o_.should_stop && o_.should_stop()) {
            reason = 2;
          }
        }
        if (reason != 0) http.stop();
        cv.wait_for(lock, milliseconds(50));
      }
    });

    int status = 0;
    std::string content_type;
    std::string error_body;
    std::optional<json> end_event;
    std::string parse_problem;
    SseParser parser([&](const SseEvent& e) {
      try {
        if (e.event == "iteration") {
          deliver(iteration_from_json(json::parse(e.data)));
        } else if (e.event == "end") {
          end_event = json::parse(e.data);
          return false;  // the stream is over
        }
      } catch (const std::exception& ex) {
        parse_problem = std::string("bad event: ") + ex.what();
        return false;
      }
      return true;
    });
    httplib::Headers headers{{"Accept", "text/event-stream"},
                             {"User-Agent", s_.options.user_agent}};
    const std::string path = s_.prefix + job_path(id_) + "/events?since=" + std::to_string(since_);
    const httplib::Result r = http.Get(
        path, headers,
        [&](const httplib::Response& res) {
          status = res.status;
          content_type = res.get_header_value("Content-Type");
          return true;
        },
        [&](const char* data, std::size_t size) {
          if (reason != 0) return false;
          if (status != 200 || content_type.find("text/event-stream") == std::string::npos) {
            if (error_body.size() < 65536) error_body.append(data, size);
            return true;
          }
          return parser.feed(std::string_view(data, size));
        });
    {
      const std::lock_guard lock(mutex);
      request_done = true;
    }
    cv.notify_all();
    watchdog.join();

    if (end_event) return final_job(end_event);
    if (reason == 1) return Result<JobInfo>(timed_out());
    if (reason == 2) return Result<JobInfo>(*stopped_or_interrupted());
    if (!parse_problem.empty()) {
      fallback(parse_problem);
      return std::nullopt;
    }
    if (r && status != 200) {
      const ClientError e = http_error(status, error_body, r->headers);
      if (e.code == "job_not_found") return Result<JobInfo>(e);
      fallback("the event stream answered " + e.describe());
      return std::nullopt;
    }
    if (r && content_type.find("text/event-stream") == std::string::npos) {
      fallback("the event stream is not text/event-stream (" + content_type + ")");
      return std::nullopt;
    }
    fallback(r ? "the event stream ended before the job did"
               : "the event stream broke: " + transport_text(r.error()));
    return std::nullopt;
  }

  std::optional<ClientError> stopped_or_interrupted() const {
    if (auto s = stopped()) return s;
    return make_error(ErrorKind::interrupted, "interrupted",
                      "stopped following " + id_ + " (it goes on)");
  }

  /// Polls the history until the job has finished.
  Result<JobInfo> poll() {
    for (;;) {
      if (auto stop = stopped()) return *stop;
      Result<Answer> a =
          exchange(s_, get_request(job_path(id_) + "/history?since=" + std::to_string(since_)),
                   call_deadline());
      if (!a) return wait_error(a.error());
      if (a->status != 200) return answer_error(*a);
      History h;
      try {
        h = history_from_json(json::parse(a->body));
      } catch (const std::exception& ex) {
        return make_error(ErrorKind::protocol, "unexpected_document",
                          std::string("the history is not what the API describes: ") + ex.what());
      }
      for (IterationProgress& p : h.entries) deliver(std::move(p));
      if (is_finished(h.status)) return final_job(std::nullopt);
      // Sleep in slices, so that a stop or the deadline is noticed within 50 ms.
      const auto wake = Clock::now() + o_.poll_interval;
      while (Clock::now() < wake) {
        if (auto stop = stopped()) return *stop;
        std::this_thread::sleep_for(
            std::min<Clock::duration>(milliseconds(50), wake - Clock::now()));
      }
    }
  }

  const Settings& s_;
  std::string id_;
  const WaitOptions& o_;
  std::size_t since_;
  std::size_t total_ = 0;
  Clock::time_point deadline_;
};

}  // namespace

Result<JobInfo> Client::wait(const std::string& id,
                             std::function<void(const IterationProgress&)> on_progress,
                             std::chrono::milliseconds timeout) const {
  WaitOptions o;
  o.on_progress = std::move(on_progress);
  o.timeout = timeout;
  return wait(id, o);
}

Result<JobInfo> Client::wait(const std::string& id, const WaitOptions& options) const {
  return Follower(*settings_, id, options).run();
}

}  // namespace ehatune::client
