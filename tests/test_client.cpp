// ehatune::client against a real service started in-process on an ephemeral loopback port, and
// against tiny fake servers (httplib::Server) for what a healthy service never does: answer 503
// and recover, break an event stream, answer nonsense, or not answer at all.

#include "ehatune/client/client.hpp"
#include "ehatune/client/sse.hpp"
#include "ehatune/core/job.hpp"
#include "ehatune/wire/job_spec_json.hpp"
#include "ehatune/wire/result_json.hpp"
#include "result_test_support.hpp"
#include "server_test_support.hpp"

#include <atomic>
#include <mutex>
#include <vector>

namespace ehatune::test {
namespace {

using client::Client;
using client::ClientOptions;
using client::ErrorKind;
using client::IterationProgress;
using client::JobState;
using client::WaitOptions;
using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

/// Options for tests: short timeouts, a deterministic backoff.
ClientOptions quick_options(std::chrono::milliseconds timeout = 10s) {
  ClientOptions o;
  o.timeout = timeout;
  o.connect_timeout = 2s;
  o.retry.max_attempts = 4;
  o.retry.initial_backoff = 20ms;
  o.retry.max_backoff = 200ms;
  o.retry.jitter = 0.0;
  return o;
}

/// A spec long enough to still be running when the test looks (4 x 2000 x 0.1 s, ~minutes).
json long_spec() {
  return small_spec(4, 2000, 0.1);
}

/// A port nothing listens on: bound, then closed.
int closed_port() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  addr.sin_port = 0;
  EXPECT_EQ(::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr), 0);
  socklen_t len = sizeof addr;
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len);
  ::close(fd);
  return ntohs(addr.sin_port);
}

/// A socket that listens but never accepts: connections complete (the kernel's backlog) and
/// then nothing is ever answered.
class SilentListener {
 public:
  SilentListener() {
    fd_ = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    EXPECT_EQ(::bind(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr), 0);
    EXPECT_EQ(::listen(fd_, 16), 0);
    socklen_t len = sizeof addr;
    ::getsockname(fd_, reinterpret_cast<sockaddr*>(&addr), &len);
    port_ = ntohs(addr.sin_port);
  }
  ~SilentListener() { ::close(fd_); }
  SilentListener(const SilentListener&) = delete;
  SilentListener& operator=(const SilentListener&) = delete;
  [[nodiscard]] std::string url() const { return "http://127.0.0.1:" + std::to_string(port_); }

 private:
  int fd_ = -1;
  int port_ = 0;
};

/// An httplib::Server on 127.0.0.1:<any port>, listening in a thread; set routes before start().
class FakeServer {
 public:
  FakeServer() = default;
  ~FakeServer() {
    server.stop();
    if (thread_.joinable()) thread_.join();
  }
  FakeServer(const FakeServer&) = delete;
  FakeServer& operator=(const FakeServer&) = delete;

  void start() {
    port_ = server.bind_to_any_port("127.0.0.1");
    ASSERT_GT(port_, 0);
    thread_ = std::thread([this] { server.listen_after_bind(); });
  }
  [[nodiscard]] std::string url() const { return "http://127.0.0.1:" + std::to_string(port_); }

  httplib::Server server;

 private:
  int port_ = -1;
  std::thread thread_;
};

/// A job document as the service writes it.
json job_document(const std::string& id, const std::string& status, std::size_t iteration,
                  std::size_t iterations) {
  return json{{"id", id},
              {"name", ""},
              {"status", status},
              {"progress",
               {{"iteration", iteration},
                {"iterations", iterations},
                {"evaluations", iteration * 4},
                {"fraction", static_cast<double>(iteration) / static_cast<double>(iterations)},
                {"elapsed_seconds", 0.5},
                {"eta_seconds", 0.0}}},
              {"best", nullptr},
              {"created_at", "2024-01-01T00:00:00Z"},
              {"started_at", nullptr},
              {"finished_at", nullptr},
              {"stop_reason", nullptr},
              {"cancel_requested", false},
              {"error", nullptr},
              {"has_result", status == "succeeded"},
              {"links", json::object()}};
}

json history_entry(std::size_t iteration) {
  return json{{"iteration", iteration},
              {"evaluations", iteration * 4},
              {"gbest", {{"kp", 100.0}, {"ki", 10.0}, {"kd", 1.0}}},
              {"gbest_cost", 1.0 / static_cast<double>(iteration)},
              {"gbest_status", "ok"},
              {"best_cost", 1.0},
              {"mean_cost", 2.0},
              {"failed", 0},
              {"diversity", 0.1}};
}

std::string sse(const std::string& event, const json& data, std::optional<std::size_t> id = {}) {
  std::string out;
  if (id) out += "id: " + std::to_string(*id) + "\n";
  return out + "event: " + event + "\ndata: " + data.dump() + "\n\n";
}

/// Records the iterations wait() reports.
struct Recorder {
  std::vector<std::size_t> iterations;
  std::vector<std::size_t> totals;
  std::function<void(const IterationProgress&)> callback() {
    return [this](const IterationProgress& p) {
      iterations.push_back(p.iteration);
      totals.push_back(p.total_iterations);
    };
  }
};

std::vector<std::size_t> one_to(std::size_t n) {
  std::vector<std::size_t> v;
  for (std::size_t i = 1; i <= n; ++i) v.push_back(i);
  return v;
}

// =============================================================================================
// The SSE parser

TEST(SseParser, ParsesEventsSplitAnywhereWithAnyLineEnding) {
  const std::string stream =
      ": keep-alive\n\nid: 1\nevent: iteration\ndata: {\"a\": 1}\n\n"
      "id: 2\r\nevent: iteration\r\ndata: line one\r\ndata: line two\r\n\r\n"
      "event: end\rdata: {}\r\r"
      "data: no event name\n\n";
  for (std::size_t chunk :
       {std::size_t{1}, std::size_t{2}, std::size_t{3}, std::size_t{7}, stream.size()}) {
    std::vector<client::SseEvent> events;
    client::SseParser parser([&](const client::SseEvent& e) {
      events.push_back(e);
      return true;
    });
    for (std::size_t i = 0; i < stream.size(); i += chunk) {
      ASSERT_TRUE(parser.feed(std::string_view(stream).substr(i, chunk)));
    }
    ASSERT_EQ(events.size(), 4U) << "chunk " << chunk;
    EXPECT_EQ(events[0].event, "iteration");
    EXPECT_EQ(events[0].data, "{\"a\": 1}");
    EXPECT_EQ(events[0].id, "1");
    EXPECT_EQ(events[1].data, "line one\nline two");
    EXPECT_EQ(events[1].id, "2");
    EXPECT_EQ(events[2].event, "end");
    EXPECT_EQ(events[2].data, "{}");
    EXPECT_FALSE(events[2].id.has_value());
    EXPECT_EQ(events[3].event, "message");
    EXPECT_EQ(parser.last_event_id(), "2");
  }
}

TEST(SseParser, StopsWhenTheHandlerSaysSo) {
  int seen = 0;
  client::SseParser parser([&](const client::SseEvent&) { return ++seen < 2; });
  EXPECT_FALSE(parser.feed("data: 1\n\ndata: 2\n\ndata: 3\n\n"));
  EXPECT_EQ(seen, 2);
  EXPECT_FALSE(parser.feed("data: 4\n\n"));
  EXPECT_EQ(seen, 2);
}

// =============================================================================================
// Construction and values

TEST(ClientBasics, RejectsAMalformedUrlAndNormalisesAGoodOne) {
  EXPECT_THROW(Client("127.0.0.1:8080"), std::invalid_argument);
  EXPECT_THROW(Client("ftp://127.0.0.1"), std::invalid_argument);
  EXPECT_THROW(Client("http://"), std::invalid_argument);
  EXPECT_THROW(Client("http://host:99999"), std::invalid_argument);
  EXPECT_EQ(Client("http://127.0.0.1:8080/").url(), "http://127.0.0.1:8080");
  EXPECT_EQ(Client("http://example.org/ehatune/").url(), "http://example.org/ehatune");
}

TEST(ClientBasics, ValueOfAnErrorThrowsInsteadOfCrashing) {
  client::ClientError e;
  e.kind = ErrorKind::http;
  e.http_status = 404;
  e.code = "job_not_found";
  const client::Result<int> r(e);
  EXPECT_FALSE(r.ok());
  EXPECT_THROW((void)r.value(), client::BadResultAccess);
  EXPECT_EQ(r.error().describe(), "HTTP 404 job_not_found");
}

// =============================================================================================
// Every call against the real service

class ClientAgainstServer : public ::testing::Test {
 protected:
  TestServer server_;
  Client client_{server_.base_url(), quick_options()};
};

TEST_F(ClientAgainstServer, SubmitWaitHistoryResultAndListAJob) {
  const json spec_doc = small_spec(4, 5, 0.05);
  const auto submitted = client_.submit(spec_doc);
  ASSERT_TRUE(submitted) << submitted.error().describe();
  const std::string id = submitted->id;
  EXPECT_FALSE(id.empty());
  EXPECT_FALSE(submitted->finished());
  EXPECT_EQ(submitted->progress.iterations, 5U);
  const JobSpec spec = wire::parse_job_spec(spec_doc);
  EXPECT_EQ(submitted->spec, wire::to_json(spec));  // the normalised spec

  Recorder rec;
  std::vector<std::string> fallbacks;
  WaitOptions w;
  w.on_progress = rec.callback();
  w.timeout = 60s;
  w.on_fallback = [&](const std::string& why) { fallbacks.push_back(why); };
  const auto done = client_.wait(id, w);
  ASSERT_TRUE(done) << done.error().describe();
  EXPECT_EQ(done->status, JobState::succeeded);
  EXPECT_TRUE(done->has_result);
  EXPECT_EQ(done->progress.iteration, 5U);
  EXPECT_EQ(rec.iterations, one_to(5));
  EXPECT_EQ(rec.totals, std::vector<std::size_t>(5, 5));
  EXPECT_TRUE(fallbacks.empty()) << fallbacks.front();

  const auto got = client_.get(id);
  ASSERT_TRUE(got) << got.error().describe();
  EXPECT_EQ(got->status, JobState::succeeded);
  EXPECT_EQ(got->stop_reason, "iterations");
  ASSERT_TRUE(got->best_cost.has_value());

  const auto all = client_.history(id);
  ASSERT_TRUE(all) << all.error().describe();
  EXPECT_EQ(all->entries.size(), 5U);
  EXPECT_EQ(all->next_since, 5U);
  EXPECT_EQ(all->status, JobState::succeeded);
  const auto later = client_.history(id, 3);
  ASSERT_TRUE(later) << later.error().describe();
  ASSERT_EQ(later->entries.size(), 2U);
  EXPECT_EQ(later->entries[0].iteration, 4U);
  EXPECT_EQ(later->entries[1].iteration, 5U);
  EXPECT_DOUBLE_EQ(later->entries[1].gbest_cost, *got->best_cost);

  // The result is what the engine computes for the same spec, bit for bit.
  const auto result = client_.result(id);
  ASSERT_TRUE(result) << result.error().describe();
  const TuningOutcome local = run_tuning(spec);
  json expected = wire::to_json(local, spec);
  expected["spec"] = wire::to_json(spec);
  EXPECT_EQ(without_elapsed(result->raw), without_elapsed(expected));
  EXPECT_EQ(result->status, client::SimStatus::ok);
  EXPECT_EQ(result->history.size(), 5U);
  EXPECT_EQ(result->evaluations, 20U);
  EXPECT_EQ(result->gains.parallel.kp, local.best.controller.gains.kp);
  EXPECT_EQ(result->metrics.rmse, local.best.result.metrics.rmse);
  EXPECT_EQ(result->trace.size(), local.best.result.trace.size());

  const auto page = client_.list();
  ASSERT_TRUE(page) << page.error().describe();
  ASSERT_FALSE(page->jobs.empty());
  EXPECT_EQ(page->jobs.front().id, id);
  EXPECT_FALSE(page->next.has_value());
}

TEST_F(ClientAgainstServer, ListFiltersAndPages) {
  std::vector<std::string> ids;
  for (int i = 0; i < 3; ++i) {
    const auto j = client_.submit(small_spec(4, 2, 0.05));
    ASSERT_TRUE(j) << j.error().describe();
    ids.push_back(j->id);
  }
  for (const std::string& id : ids) ASSERT_TRUE(client_.wait(id, {}, 60s));
  client::ListQuery q;
  q.limit = 2;
  q.status = JobState::succeeded;
  const auto first = client_.list(q);
  ASSERT_TRUE(first) << first.error().describe();
  ASSERT_EQ(first->jobs.size(), 2U);
  EXPECT_EQ(first->jobs[0].id, ids[2]);  // newest first
  ASSERT_TRUE(first->next.has_value());
  q.cursor = first->jobs.back().id;
  const auto second = client_.list(q);
  ASSERT_TRUE(second) << second.error().describe();
  ASSERT_EQ(second->jobs.size(), 1U);
  EXPECT_EQ(second->jobs[0].id, ids[0]);
  q.status = JobState::failed;
  q.cursor.reset();
  const auto none = client_.list(q);
  ASSERT_TRUE(none);
  EXPECT_TRUE(none->jobs.empty());
}

TEST_F(ClientAgainstServer, BadSpecIsAnHttpErrorNamingThePath) {
  const auto r = client_.submit(json{{"tuner", {{"particles", 0}}}});
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().kind, ErrorKind::http);
  EXPECT_EQ(r.error().http_status, 400);
  EXPECT_EQ(r.error().code, "out_of_range");
  EXPECT_EQ(r.error().path, "/tuner/particles");
  EXPECT_EQ(r.error().attempts, 1);  // a 400 is not retried
  EXPECT_NE(r.error().describe().find("/tuner/particles"), std::string::npos);
}

TEST_F(ClientAgainstServer, SameIdempotencyKeySameJob) {
  client::SubmitOptions o;
  o.idempotency_key = "lab-7";
  const auto a = client_.submit(small_spec(4, 2, 0.05), o);
  const auto b = client_.submit(small_spec(4, 2, 0.05), o);
  ASSERT_TRUE(a && b);
  EXPECT_EQ(a->id, b->id);
  const auto c = client_.submit(small_spec(4, 3, 0.05), o);
  ASSERT_FALSE(c);
  EXPECT_EQ(c.error().http_status, 422);
  EXPECT_EQ(c.error().path, "header:Idempotency-Key");
  // Without a key, each submit() is a new job (each call makes its own key).
  const auto d = client_.submit(small_spec(4, 2, 0.05));
  const auto e = client_.submit(small_spec(4, 2, 0.05));
  ASSERT_TRUE(d && e);
  EXPECT_NE(d->id, e->id);
}

TEST_F(ClientAgainstServer, UnknownJobIsNotFound) {
  for (const auto& r :
       {client_.get("job-999"), client_.cancel("job-999"), client_.wait("job-999", {}, 5s)}) {
    ASSERT_FALSE(r);
    EXPECT_EQ(r.error().kind, ErrorKind::http);
    EXPECT_EQ(r.error().http_status, 404);
    EXPECT_EQ(r.error().code, "job_not_found");
  }
  const auto h = client_.history("job-999");
  ASSERT_FALSE(h);
  EXPECT_EQ(h.error().code, "job_not_found");
}

TEST_F(ClientAgainstServer, ResultBeforeTheEndThenCancel) {
  const auto job = client_.submit(long_spec());
  ASSERT_TRUE(job) << job.error().describe();
  const auto early = client_.result(job->id);
  ASSERT_FALSE(early);
  EXPECT_EQ(early.error().http_status, 409);
  EXPECT_EQ(early.error().code, "job_not_finished");
  EXPECT_EQ(early.error().retry_after_seconds, 1);

  const auto cancelled = client_.cancel(job->id);
  ASSERT_TRUE(cancelled) << cancelled.error().describe();
  EXPECT_TRUE(cancelled->cancel_requested || cancelled->status == JobState::cancelled);
  const auto ended = client_.wait(job->id, {}, 30s);
  ASSERT_TRUE(ended) << ended.error().describe();
  EXPECT_EQ(ended->status, JobState::cancelled);
  const auto again = client_.cancel(job->id);  // already cancelled: 200
  ASSERT_TRUE(again) << again.error().describe();
  EXPECT_EQ(again->status, JobState::cancelled);

  const auto quick = client_.submit(small_spec(4, 2, 0.05));
  ASSERT_TRUE(quick);
  ASSERT_TRUE(client_.wait(quick->id, {}, 30s));
  const auto late = client_.cancel(quick->id);
  ASSERT_FALSE(late);
  EXPECT_EQ(late.error().http_status, 409);
  EXPECT_EQ(late.error().code, "job_finished");
}

TEST_F(ClientAgainstServer, SimulateIsTheEngineRun) {
  const json doc{
      {"simulation", {{"duration", 0.1}}},
      {"controller", {{"type", "pid"}, {"gains", {{"kp", 1020}, {"ti", 0.015}, {"td", 0.0038}}}}}};
  const auto r = client_.simulate(doc);
  ASSERT_TRUE(r) << r.error().describe();
  const SimulationOutcome local = run_simulation(wire::parse_job_spec(doc));
  EXPECT_EQ(r->raw, wire::to_json(local));
  EXPECT_EQ(r->status, client::SimStatus::ok);
  EXPECT_EQ(r->metrics.rmse, local.result.metrics.rmse);
  EXPECT_EQ(r->gains.controller, client::ControllerType::pid);
  ASSERT_TRUE(r->gains.standard.has_value());
  EXPECT_NEAR(r->gains.standard->ti, 0.015, 1e-12);
  EXPECT_EQ(r->trace.size(), local.result.trace.size());

  JobSpec typed;
  typed.simulation.duration = 0.05;
  const auto t = client_.simulate(wire::to_json(typed));  // an engine spec, written by wire
  ASSERT_TRUE(t) << t.error().describe();
  EXPECT_EQ(t->metrics.samples, 50U);

  const auto over = client_.simulate(json{{"simulation", {{"duration", 100.0}}}});
  ASSERT_FALSE(over);
  EXPECT_EQ(over.error().http_status, 400);
  EXPECT_EQ(over.error().code, "over_limit");
}

TEST_F(ClientAgainstServer, ZieglerNicholsIsTheEngineRun) {
  const auto r = client_.ziegler_nichols(json::object());
  ASSERT_TRUE(r) << r.error().describe();
  const ZieglerNicholsResult local = run_ziegler_nichols(JobSpec{});
  ASSERT_TRUE(r->found);
  EXPECT_EQ(r->ku, local.ku);
  EXPECT_EQ(r->tu, local.tu);
  EXPECT_EQ(r->pid.parallel.kp, local.pid.parallel.kp);
  EXPECT_EQ(r->pid.parallel.ki, local.pid.parallel.ki);
  EXPECT_EQ(r->pid.parallel.kd, local.pid.parallel.kd);
  EXPECT_EQ(r->pi.standard.ti, local.pi.standard.ti);
  EXPECT_EQ(r->simulations, local.simulations);
}

TEST_F(ClientAgainstServer, WaitByPollingAndFromAnIteration) {
  const auto job = client_.submit(small_spec(4, 6, 0.05));
  ASSERT_TRUE(job);
  Recorder rec;
  WaitOptions w;
  w.use_events = false;
  w.poll_interval = 20ms;
  w.on_progress = rec.callback();
  w.timeout = 60s;
  const auto done = client_.wait(job->id, w);
  ASSERT_TRUE(done) << done.error().describe();
  EXPECT_EQ(done->status, JobState::succeeded);
  EXPECT_EQ(rec.iterations, one_to(6));

  // A finished job: the stream replays its history from `since`.
  Recorder tail;
  WaitOptions from4;
  from4.since = 4;
  from4.on_progress = tail.callback();
  from4.timeout = 10s;
  ASSERT_TRUE(client_.wait(job->id, from4));
  EXPECT_EQ(tail.iterations, (std::vector<std::size_t>{5, 6}));
}

TEST_F(ClientAgainstServer, WaitTimesOutAndCanBeInterrupted) {
  const auto job = client_.submit(long_spec());
  ASSERT_TRUE(job);
  for (const bool events : {true, false}) {
    WaitOptions w;
    w.use_events = events;
    w.timeout = 400ms;
    const auto t0 = Clock::now();
    const auto r = client_.wait(job->id, w);
    const double took = seconds_since(t0);
    ASSERT_FALSE(r);
    EXPECT_EQ(r.error().kind, ErrorKind::timeout) << r.error().describe();
    EXPECT_GE(took, 0.35);
    EXPECT_LT(took, 1.5) << "events " << events;
  }
  std::atomic<bool> stop{false};
  WaitOptions w;
  w.should_stop = [&] { return stop.load(); };
  std::thread stopper([&] {
    std::this_thread::sleep_for(200ms);
    stop = true;
  });
  const auto t0 = Clock::now();
  const auto r = client_.wait(job->id, w);
  stopper.join();
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().kind, ErrorKind::interrupted);
  EXPECT_LT(seconds_since(t0), 1.5);
  EXPECT_TRUE(client_.cancel(job->id));
}

TEST_F(ClientAgainstServer, ReadyAndRawRequests) {
  const auto ready = client_.ready();
  ASSERT_TRUE(ready) << ready.error().describe();
  EXPECT_EQ(ready.value().at("status"), "ready");
  const auto health = client_.request("GET", "/healthz");
  ASSERT_TRUE(health);
  EXPECT_EQ(health.value().at("status"), "ok");
  const auto missing = client_.request("GET", "/v1/nothing");
  ASSERT_FALSE(missing);
  EXPECT_EQ(missing.error().http_status, 404);
}

TEST(ClientAuth, TheBearerTokenOpensTheServiceAndTheEventStream) {
  server::ServerConfig config = test_config();
  config.auth_tokens = {"lab-token"};
  TestServer server(config);
  const Client anonymous(server.base_url(), quick_options());
  const auto refused = anonymous.submit(small_spec(4, 3, 0.05));
  ASSERT_FALSE(refused);
  EXPECT_EQ(refused.error().kind, ErrorKind::http);
  EXPECT_EQ(refused.error().http_status, 401);
  EXPECT_EQ(refused.error().attempts, 1);
  ClientOptions wrong_token = quick_options();
  wrong_token.bearer_token = "guess";
  EXPECT_EQ(Client(server.base_url(), wrong_token).list().error().http_status, 403);
  EXPECT_TRUE(anonymous.ready());  // probes stay open

  ClientOptions o = quick_options();
  o.bearer_token = "lab-token";
  const Client c(server.base_url(), o);
  const auto job = c.submit(small_spec(4, 3, 0.05));
  ASSERT_TRUE(job) << job.error().describe();
  Recorder rec;
  std::vector<std::string> fallbacks;
  WaitOptions w;
  w.on_progress = rec.callback();
  w.on_fallback = [&](const std::string& why) { fallbacks.push_back(why); };
  w.timeout = 30s;
  const auto done = c.wait(job->id, w);
  ASSERT_TRUE(done) << done.error().describe();
  EXPECT_EQ(done->status, JobState::succeeded);
  EXPECT_EQ(rec.iterations, one_to(3));
  EXPECT_TRUE(fallbacks.empty()) << fallbacks.front();  // the stream took the token too
  EXPECT_TRUE(c.result(job->id));
}

// =============================================================================================
// Retries, a server that is down, one that never answers

TEST(ClientRetries, RetriesA503ThatRecovers) {
  FakeServer fake;
  std::atomic<int> calls{0};
  fake.server.Get("/v1/jobs/job-1", [&](const httplib::Request&, httplib::Response& res) {
    if (++calls <= 2) {
      res.status = 503;
      res.set_header("Retry-After", "0");
      res.set_content(R"({"error": {"code": "shutting_down", "message": "busy", "path": ""}})",
                      "application/json");
      return;
    }
    res.set_content(job_document("job-1", "running", 1, 5).dump(), "application/json");
  });
  fake.start();
  const Client c(fake.url(), quick_options());
  const auto r = c.get("job-1");
  ASSERT_TRUE(r) << r.error().describe();
  EXPECT_EQ(r->status, JobState::running);
  EXPECT_EQ(calls, 3);
}

TEST(ClientRetries, HonoursRetryAfterOn429) {
  FakeServer fake;
  std::atomic<int> calls{0};
  fake.server.Post("/v1/jobs", [&](const httplib::Request& req, httplib::Response& res) {
    static std::string first_key;
    const std::string key = req.get_header_value("Idempotency-Key");
    if (++calls == 1) {
      first_key = key;
      res.status = 429;
      res.set_header("Retry-After", "1");
      res.set_content(R"({"error": {"code": "queue_full", "message": "full", "path": ""}})",
                      "application/json");
      return;
    }
    // The retry carries the same Idempotency-Key: the server cannot make two jobs.
    res.status = key == first_key && !key.empty() ? 201 : 400;
    res.set_content(job_document("job-1", "queued", 0, 5).dump(), "application/json");
  });
  fake.start();
  const Client c(fake.url(), quick_options());
  const auto t0 = Clock::now();
  const auto r = c.submit(json::object());
  const double took = seconds_since(t0);
  ASSERT_TRUE(r) << r.error().describe();
  EXPECT_EQ(calls, 2);
  EXPECT_GE(took, 0.95);
  EXPECT_LT(took, 3.0);
}

TEST(ClientRetries, GivesUpAfterMaxAttemptsWithTheLastAnswer) {
  FakeServer fake;
  std::atomic<int> calls{0};
  fake.server.Get("/readyz", [&](const httplib::Request&, httplib::Response& res) {
    ++calls;
    res.status = 503;
    res.set_content(R"({"error": {"code": "not_ready", "message": "stopping", "path": ""}})",
                    "application/json");
  });
  fake.server.Get("/v1/jobs/job-1", [&](const httplib::Request&, httplib::Response& res) {
    ++calls;
    res.status = 503;
    res.set_header("Retry-After", "0");
    res.set_content(R"({"error": {"code": "shutting_down", "message": "stopping", "path": ""}})",
                    "application/json");
  });
  fake.start();
  ClientOptions o = quick_options();
  o.retry.max_attempts = 3;
  const Client c(fake.url(), o);
  const auto r = c.get("job-1");
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().kind, ErrorKind::http);
  EXPECT_EQ(r.error().http_status, 503);
  EXPECT_EQ(r.error().code, "shutting_down");
  EXPECT_EQ(r.error().attempts, 3);
  EXPECT_EQ(r.error().retry_after_seconds, 0);
  EXPECT_EQ(calls, 3);

  calls = 0;
  const auto ready = c.ready();  // one attempt: a readiness probe answers at once
  ASSERT_FALSE(ready);
  EXPECT_EQ(ready.error().code, "not_ready");
  EXPECT_EQ(calls, 1);
}

TEST(ClientRetries, ALongRetryAfterOrBackoffNeverOutlastsTheTimeout) {
  FakeServer fake;
  std::atomic<int> calls{0};
  fake.server.Get("/v1/jobs/long", [&](const httplib::Request&, httplib::Response& res) {
    ++calls;
    res.status = 503;
    res.set_header("Retry-After", "60");
    res.set_content(R"({"error": {"code": "shutting_down", "message": "later", "path": ""}})",
                    "application/json");
  });
  fake.server.Get("/v1/jobs/busy", [&](const httplib::Request&, httplib::Response& res) {
    ++calls;
    res.status = 503;  // no Retry-After: the exponential backoff applies
    res.set_content(R"({"error": {"code": "shutting_down", "message": "later", "path": ""}})",
                    "application/json");
  });
  fake.start();
  ClientOptions o = quick_options(700ms);
  o.retry.max_attempts = 100;
  o.retry.initial_backoff = 100ms;
  o.retry.max_backoff = 10s;
  const Client c(fake.url(), o);
  auto t0 = Clock::now();
  const auto r = c.get("long");
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().attempts, 1);  // 60 s is past the 30 s max_retry_after and the timeout
  EXPECT_EQ(r.error().retry_after_seconds, 60);
  EXPECT_LT(seconds_since(t0), 0.5);

  calls = 0;
  t0 = Clock::now();
  const auto b = c.get("busy");
  const double took = seconds_since(t0);
  ASSERT_FALSE(b);
  EXPECT_EQ(b.error().http_status, 503);
  EXPECT_EQ(calls, 3);  // 0 ms, +100 ms, +200 ms; the next (+400 ms) would pass 700 ms
  EXPECT_LT(took, 0.7 + 0.3);
}

TEST(ClientDown, AServerThatIsDownIsATransportErrorWithinTheTimeout) {
  const std::string url = "http://127.0.0.1:" + std::to_string(closed_port());
  ClientOptions o;  // the defaults: 4 attempts, 200 ms backoff doubling, jitter
  o.timeout = 3s;
  const Client c(url, o);
  const auto t0 = Clock::now();
  const auto r = c.get("job-1");
  const double took = seconds_since(t0);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().kind, ErrorKind::transport) << r.error().describe();
  EXPECT_EQ(r.error().code, "connection");
  EXPECT_EQ(r.error().attempts, 4);
  EXPECT_NE(r.error().message.find(url), std::string::npos);
  EXPECT_LT(took, 3.0 + 0.5);

  // Every call, including wait, reports it the same way.
  ClientOptions fast = quick_options(1s);
  const Client d(url, fast);
  for (const auto& e : {d.submit(json::object()).error(), d.list().error(),
                        d.simulate(json::object()).error(), d.wait("job-1", {}, 5s).error()}) {
    EXPECT_EQ(e.kind, ErrorKind::transport) << e.describe();
  }
}

TEST(ClientDown, AServerThatNeverAnswersTimesOut) {
  const SilentListener silent;
  ClientOptions o = quick_options(800ms);
  const Client c(silent.url(), o);
  const auto t0 = Clock::now();
  const auto r = c.get("job-1");
  const double took = seconds_since(t0);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().kind, ErrorKind::timeout) << r.error().describe();
  EXPECT_GE(took, 0.7);
  EXPECT_LT(took, 0.8 + 0.5);

  // wait() is bounded by its own timeout too.
  const auto t1 = Clock::now();
  const auto w = Client(silent.url(), quick_options(10s)).wait("job-1", {}, 600ms);
  ASSERT_FALSE(w);
  EXPECT_EQ(w.error().kind, ErrorKind::timeout) << w.error().describe();
  EXPECT_LT(seconds_since(t1), 0.6 + 0.5);
}

// =============================================================================================
// Headers, protocol errors, the polling fallback

TEST(ClientHeaders, SendsTheBearerTokenUserAgentAndIdempotencyKey) {
  FakeServer fake;
  std::mutex mutex;
  std::vector<httplib::Headers> seen;
  const auto record = [&](const httplib::Request& req, httplib::Response& res) {
    {
      const std::lock_guard lock(mutex);
      seen.push_back(req.headers);
    }
    res.status = req.method == "POST" ? 201 : 200;
    res.set_content(job_document("job-1", "queued", 0, 5).dump(), "application/json");
  };
  fake.server.Post("/v1/jobs", record);
  fake.server.Get("/v1/jobs/job-1", record);
  fake.start();
  ClientOptions o = quick_options();
  o.bearer_token = "s3cret";
  const Client c(fake.url(), o);
  client::SubmitOptions so;
  so.idempotency_key = "key-1";
  ASSERT_TRUE(c.submit(json::object(), so));
  ASSERT_TRUE(c.get("job-1"));
  ASSERT_EQ(seen.size(), 2U);
  for (const auto& h : seen) {
    EXPECT_EQ(h.find("Authorization")->second, "Bearer s3cret");
    EXPECT_EQ(h.find("User-Agent")->second, "ehatune-client/0.1.0");
    EXPECT_EQ(h.find("Accept")->second, "application/json");
  }
  EXPECT_EQ(seen[0].find("Idempotency-Key")->second, "key-1");
  EXPECT_EQ(seen[0].find("Content-Type")->second, "application/json");

  const Client anonymous(fake.url(), quick_options());
  ASSERT_TRUE(anonymous.get("job-1"));
  EXPECT_EQ(seen.back().count("Authorization"), 0U);
}

TEST(ClientProtocol, NonsenseIsAProtocolError) {
  FakeServer fake;
  fake.server.Get("/v1/jobs/text", [](const httplib::Request&, httplib::Response& res) {
    res.set_content("hello", "text/plain");
  });
  fake.server.Get("/v1/jobs/shape", [](const httplib::Request&, httplib::Response& res) {
    res.set_content(R"({"id": "shape", "status": "sleeping"})", "application/json");
  });
  fake.server.Get("/v1/jobs/html", [](const httplib::Request&, httplib::Response& res) {
    res.status = 502;
    res.set_content("<html>bad gateway</html>", "text/html");
  });
  fake.start();
  const Client c(fake.url(), quick_options());
  const auto text = c.get("text");
  ASSERT_FALSE(text);
  EXPECT_EQ(text.error().kind, ErrorKind::protocol);
  EXPECT_EQ(text.error().code, "bad_json");
  const auto shape = c.get("shape");
  ASSERT_FALSE(shape);
  EXPECT_EQ(shape.error().kind, ErrorKind::protocol);
  EXPECT_EQ(shape.error().path, "/status");
  const auto html = c.get("html");  // an error status without the API's error document
  ASSERT_FALSE(html);
  EXPECT_EQ(html.error().kind, ErrorKind::http);
  EXPECT_EQ(html.error().http_status, 502);
  EXPECT_EQ(html.error().code, "http_502");
}

/// A fake service for wait(): job-1 has 5 iterations, all done; its event stream is broken in
/// the way `events_mode` says.
class BrokenStream : public ::testing::TestWithParam<std::string> {};

TEST_P(BrokenStream, WaitFallsBackToPollingAndReportsEachIterationOnce) {
  const std::string mode = GetParam();
  FakeServer fake;
  std::atomic<int> history_calls{0};
  fake.server.Get("/v1/jobs/job-1", [](const httplib::Request&, httplib::Response& res) {
    res.set_content(job_document("job-1", "succeeded", 5, 5).dump(), "application/json");
  });
  fake.server.Get("/v1/jobs/job-1/events", [mode](const httplib::Request&, httplib::Response& res) {
    if (mode == "not_found") {  // an older server without the route
      res.status = 404;
      res.set_content(R"({"error": {"code": "not_found", "message": "no route", "path": ""}})",
                      "application/json");
    } else if (mode == "breaks") {  // two iterations, then the connection ends
      res.set_content(sse("iteration", history_entry(1), 1) + sse("iteration", history_entry(2), 2),
                      "text/event-stream");
    } else {  // garbage
      res.set_content("event: iteration\ndata: {not json\n\n", "text/event-stream");
    }
  });
  fake.server.Get("/v1/jobs/job-1/history",
                  [&](const httplib::Request& req, httplib::Response& res) {
                    ++history_calls;
                    const std::size_t since = std::stoul(req.get_param_value("since"));
                    json entries = json::array();
                    for (std::size_t i = since + 1; i <= 5; ++i)
                      entries.push_back(history_entry(i));
                    res.set_content(json{{"id", "job-1"},
                                         {"status", "succeeded"},
                                         {"since", since},
                                         {"next_since", 5},
                                         {"iterations", 5},
                                         {"history", entries}}
                                        .dump(),
                                    "application/json");
                  });
  fake.start();
  const Client c(fake.url(), quick_options());
  Recorder rec;
  std::vector<std::string> fallbacks;
  WaitOptions w;
  w.on_progress = rec.callback();
  w.on_fallback = [&](const std::string& why) { fallbacks.push_back(why); };
  w.timeout = 10s;
  const auto r = c.wait("job-1", w);
  ASSERT_TRUE(r) << r.error().describe();
  EXPECT_EQ(r->status, JobState::succeeded);
  EXPECT_EQ(rec.iterations, one_to(5));
  EXPECT_EQ(fallbacks.size(), 1U);
  EXPECT_EQ(history_calls, 1);
}

INSTANTIATE_TEST_SUITE_P(Modes, BrokenStream, ::testing::Values("not_found", "breaks", "garbage"));

}  // namespace
}  // namespace ehatune::test
