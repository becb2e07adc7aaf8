// The HTTP API against the real service on an ephemeral loopback port: submit, poll, history,
// events, result, cancel, concurrency limits, idempotency, listing, synchronous endpoints,
// operations endpoints and the access log.

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <mutex>

#include "ehatune/wire/job_spec_json.hpp"
#include "ehatune/wire/result_json.hpp"
#include "server_test_support.hpp"

namespace ehatune::test {
namespace {

double seconds_since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

/// Server-sent events of one stream: (event, id, data).
struct Event {
  std::string event;
  std::string id;
  std::string data;
};

/// Splits complete events off the front of `buffer`.
void take_events(std::string& buffer, std::vector<Event>& out) {
  for (auto end = buffer.find("\n\n"); end != std::string::npos; end = buffer.find("\n\n")) {
    const std::string block = buffer.substr(0, end);
    buffer.erase(0, end + 2);
    Event e;
    std::istringstream lines(block);
    std::string line;
    while (std::getline(lines, line)) {
      if (line.starts_with("event: ")) e.event = line.substr(7);
      if (line.starts_with("id: ")) e.id = line.substr(4);
      if (line.starts_with("data: ")) e.data += line.substr(6);
    }
    if (!e.event.empty()) out.push_back(e);  // comments (": keep-alive") carry no event
  }
}

// Must-show 2: progress is monotone while polling; ?since returns only new iterations; the event
// stream delivers every iteration in order and an end event.
TEST(ServerApi, ProgressIsMonotoneSinceReturnsNewIterationsAndEventsDeliverEveryIteration) {
  TestServer server;
  auto client = server.client();
  const int iterations = 25;
  const std::string id = submit(client, small_spec(4, iterations, 0.2));

  std::vector<Event> events;
  std::thread stream([&] {
    auto c = server.client();
    std::string buffer;
    const auto r = c.Get(("/v1/jobs/" + id + "/events").c_str(), [&](const char* data, size_t n) {
      buffer.append(data, n);
      take_events(buffer, events);
      return true;
    });
    EXPECT_TRUE(r) << httplib::to_string(r.error());
    if (r) {
      EXPECT_EQ(r->status, 200);
      EXPECT_EQ(r->get_header_value("Content-Type"), "text/event-stream");
    }
  });

  json last_progress = {{"iteration", 0}, {"evaluations", 0}, {"fraction", 0.0}};
  std::size_t since = 0;
  std::vector<json> collected;
  std::size_t polls = 0;
  std::size_t polls_with_news = 0;
  const auto deadline = std::chrono::steady_clock::now() + 60s;
  for (;;) {
    ASSERT_LT(std::chrono::steady_clock::now(), deadline);
    const json job = get_json(client, "/v1/jobs/" + id);
    const json& p = job.at("progress");
    EXPECT_GE(p.at("iteration"), last_progress.at("iteration"));
    EXPECT_GE(p.at("evaluations"), last_progress.at("evaluations"));
    EXPECT_GE(p.at("fraction"), last_progress.at("fraction"));
    EXPECT_EQ(p.at("iterations"), iterations);
    last_progress = p;

    const json h = get_json(client, "/v1/jobs/" + id + "/history?since=" + std::to_string(since));
    EXPECT_EQ(h.at("since"), since);
    for (const json& e : h.at("history")) {
      EXPECT_EQ(e.at("iteration"), since + 1);  // only new ones, in order, none skipped
      since = e.at("iteration").get<std::size_t>();
      collected.push_back(e);
    }
    EXPECT_EQ(h.at("next_since"), since);
    ++polls;
    if (!h.at("history").empty()) ++polls_with_news;
    if (is_finished(job)) {
      EXPECT_EQ(job.at("status"), "succeeded");
      EXPECT_EQ(p.at("fraction"), 1.0);
      EXPECT_EQ(p.at("eta_seconds"), 0.0);
      break;
    }
    std::this_thread::sleep_for(2ms);
  }
  // The last entries may have come after the final status read.
  const json rest = get_json(client, "/v1/jobs/" + id + "/history?since=" + std::to_string(since));
  for (const json& e : rest.at("history")) collected.push_back(e);
  stream.join();

  const json result = get_json(client, "/v1/jobs/" + id + "/result");
  const json& history = result.at("history");
  ASSERT_EQ(history.size(), static_cast<std::size_t>(iterations));
  EXPECT_EQ(json(collected), history);
  EXPECT_GT(polls_with_news, 2u) << "polled " << polls << " times";

  ASSERT_EQ(events.size(), static_cast<std::size_t>(iterations) + 1);
  for (int i = 0; i < iterations; ++i) {
    EXPECT_EQ(events[i].event, "iteration");
    EXPECT_EQ(events[i].id, std::to_string(i + 1));
    EXPECT_EQ(json::parse(events[i].data), history[i]);
  }
  EXPECT_EQ(events.back().event, "end");
  const json end = json::parse(events.back().data);
  EXPECT_EQ(end.at("status"), "succeeded");
  EXPECT_EQ(end.at("progress").at("iteration"), iterations);

  // A late subscriber with ?since gets the rest and the end at once.
  std::vector<Event> late;
  std::string buffer;
  client.Get(("/v1/jobs/" + id + "/events?since=20").c_str(), [&](const char* d, size_t n) {
    buffer.append(d, n);
    take_events(buffer, late);
    return true;
  });
  ASSERT_EQ(late.size(), 6u);
  EXPECT_EQ(late.front().id, "21");
  EXPECT_EQ(late.back().event, "end");
}

// Must-show 3a: eight jobs submitted at once all finish, at most two running at a time.
TEST(ServerApi, EightJobsSubmittedAtOnceAllFinishWithAtMostTwoRunning) {
  TestServer server;  // --max-running-jobs 2
  std::vector<std::string> ids(8);
  std::vector<std::thread> submitters;
  for (std::size_t i = 0; i < ids.size(); ++i) {
    submitters.emplace_back([&, i] {
      auto c = server.client();
      json spec = small_spec(4, 6, 0.1);
      spec["name"] = "job " + std::to_string(i);
      ids[i] = submit(c, spec);
    });
  }
  for (auto& t : submitters) t.join();

  auto client = server.client();
  std::size_t peak = 0;
  const auto deadline = std::chrono::steady_clock::now() + 60s;
  for (;;) {
    ASSERT_LT(std::chrono::steady_clock::now(), deadline);
    const json running = get_json(client, "/v1/jobs?status=running&limit=100");
    peak = std::max(peak, running.at("jobs").size());
    EXPECT_LE(running.at("jobs").size(), 2u);
    const json done = get_json(client, "/v1/jobs?status=succeeded&limit=100");
    if (done.at("jobs").size() == ids.size()) break;
    std::this_thread::sleep_for(3ms);
  }
  EXPECT_GE(peak, 1u);
  // From the recorded times: never more than two runs overlap.
  std::vector<std::pair<std::string, int>> edges;
  for (const std::string& id : ids) {
    const json job = get_json(client, "/v1/jobs/" + id);
    EXPECT_EQ(job.at("status"), "succeeded");
    edges.emplace_back(job.at("started_at").get<std::string>(), +1);
    edges.emplace_back(job.at("finished_at").get<std::string>(), -1);
  }
  std::sort(edges.begin(), edges.end());  // RFC 3339 with fixed width: text order is time order
  int running = 0;
  int overlap = 0;
  for (const auto& [time, delta] : edges) overlap = std::max(overlap, running += delta);
  EXPECT_LE(overlap, 2);
  EXPECT_EQ(overlap, 2);  // eight jobs on two runners do overlap
}

// Must-show 3b: past --queue-limit the answer is 429 with Retry-After.
TEST(ServerApi, PastTheQueueLimitTheAnswerIs429WithRetryAfter) {
  auto config = test_config();
  config.max_running_jobs = 1;
  config.queue_limit = 2;
  TestServer server(config);
  auto client = server.client();
  const std::string running = submit(client, small_spec(4, 1000, 0.1));
  wait_for_job(client, running, [](const json& j) { return j.at("status") == "running"; });
  const std::string q1 = submit(client, small_spec());
  const std::string q2 = submit(client, small_spec());
  EXPECT_EQ(get_json(client, "/v1/jobs/" + q2).at("status"), "queued");

  const auto full = post_json(client, "/v1/jobs", small_spec().dump());
  ASSERT_TRUE(full);
  EXPECT_EQ(full->status, 429);
  EXPECT_EQ(full->get_header_value("Retry-After"), "5");
  EXPECT_EQ(json::parse(full->body).at("error").at("code"), "queue_full");

  for (const auto& id : {q2, q1, running}) {
    const auto r = client.Delete(("/v1/jobs/" + id).c_str());
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, id == running ? 202 : 200);
  }
  EXPECT_EQ(wait_until_finished(client, running).at("status"), "cancelled");
  EXPECT_EQ(submit(client, small_spec()).empty(), false);  // room again
}

// Must-show 4: cancel takes a running job to `cancelled` within one iteration's time; the pool
// then serves the next job.
TEST(ServerApi, CancelStopsARunningJobWithinOneIterationAndThePoolServesTheNextJob) {
  TestServer server;
  auto client = server.client();
  const std::string id = submit(client, small_spec(4, 5000, 0.5));  // 2e5 RK4 steps per iteration
  const json before =
      wait_for_job(client, id, [](const json& j) { return j.at("progress").at("iteration") >= 4; });
  const double per_iteration = before.at("progress").at("elapsed_seconds").get<double>() /
                               before.at("progress").at("iteration").get<double>();

  const auto t0 = std::chrono::steady_clock::now();
  const auto r = client.Delete(("/v1/jobs/" + id).c_str());
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 202);
  EXPECT_TRUE(json::parse(r->body).at("cancel_requested").get<bool>());
  json job;
  for (;;) {
    job = get_json(client, "/v1/jobs/" + id);
    if (is_finished(job) || seconds_since(t0) > 30) break;
    std::this_thread::sleep_for(1ms);
  }
  const double latency = seconds_since(t0);
  std::printf("cancel: %.1f ms per iteration, cancelled after %.1f ms\n", per_iteration * 1e3,
              latency * 1e3);
  EXPECT_EQ(job.at("status"), "cancelled");
  EXPECT_EQ(job.at("stop_reason"), "cancelled");
  // The iteration in flight stops at its next control period; the best gains so far are then
  // simulated once more (one run, a fraction of an iteration). Generous slack for polling.
  EXPECT_LT(latency, 2.0 * per_iteration + 0.05);

  const std::size_t done = job.at("progress").at("iteration").get<std::size_t>();
  EXPECT_GE(done, 4u);
  EXPECT_LT(done, 5000u);
  const json history = get_json(client, "/v1/jobs/" + id + "/history");
  EXPECT_EQ(history.at("history").size(), done);  // the history is kept
  const json result = get_json(client, "/v1/jobs/" + id + "/result");
  EXPECT_EQ(result.at("stop_reason"), "cancelled");
  EXPECT_EQ(result.at("status"), "ok");

  const auto again = client.Delete(("/v1/jobs/" + id).c_str());
  ASSERT_TRUE(again);
  EXPECT_EQ(again->status, 200);  // cancelling a cancelled job is a no-op
  const std::string next = submit(client, small_spec());
  EXPECT_EQ(wait_until_finished(client, next).at("status"), "succeeded");
}

TEST(ServerApi, SubmitAnswers201WithLocationLinksAndTheNormalisedSpec) {
  TestServer server;
  auto client = server.client();
  const auto r = post_json(
      client, "/v1/jobs",
      R"({"name": "mine", "tuner": {"particles": 4, "iterations": 2}, "simulation": {"duration": 0.05}})");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 201);
  const json job = json::parse(r->body);
  EXPECT_EQ(r->get_header_value("Location"), "/v1/jobs/" + job.at("id").get<std::string>());
  EXPECT_EQ(job.at("name"), "mine");
  EXPECT_EQ(job.at("links").at("result"),
            "/v1/jobs/" + job.at("id").get<std::string>() + "/result");
  // Every default filled in.
  const JobSpec parsed = wire::parse_job_spec(job.at("spec"));
  EXPECT_EQ(job.at("spec"), wire::to_json(parsed));
  EXPECT_EQ(job.at("spec").at("tuner").at("w_max"), 0.9);
  EXPECT_EQ(job.at("spec").at("plant").at("Ps"), 10e6);

  const json done = wait_until_finished(client, job.at("id").get<std::string>());
  EXPECT_EQ(done.at("status"), "succeeded");
  EXPECT_EQ(done.at("spec"), job.at("spec"));
  EXPECT_EQ(
      done.at("best").at("cost"),
      get_json(client, "/v1/jobs/" + done.at("id").get<std::string>() + "/result").at("cost"));
  EXPECT_TRUE(done.at("has_result").get<bool>());
  EXPECT_TRUE(done.at("error").is_null());
}

TEST(ServerApi, AnIdempotencyKeyMakesRetriesReturnTheSameJob) {
  TestServer server;
  auto client = server.client();
  const httplib::Headers key{{"Idempotency-Key", "retry-me"}};
  const std::string spec = small_spec().dump();
  const auto first = post_json(client, "/v1/jobs", spec, key);
  const auto retry = post_json(client, "/v1/jobs", spec, key);
  ASSERT_TRUE(first && retry);
  EXPECT_EQ(first->status, 201);
  EXPECT_EQ(retry->status, 200);
  EXPECT_EQ(json::parse(retry->body).at("id"), json::parse(first->body).at("id"));
  EXPECT_EQ(retry->get_header_value("Location"), first->get_header_value("Location"));
  // Same meaning, different text: still the same job.
  const auto reformatted = post_json(client, "/v1/jobs", json::parse(spec).dump(4), key);
  ASSERT_TRUE(reformatted);
  EXPECT_EQ(reformatted->status, 200);

  const auto other = post_json(client, "/v1/jobs", small_spec(5).dump(), key);
  ASSERT_TRUE(other);
  EXPECT_EQ(other->status, 422);
  const json error = json::parse(other->body).at("error");
  EXPECT_EQ(error.at("code"), "idempotency_key_reused");
  EXPECT_EQ(error.at("path"), "header:Idempotency-Key");
  EXPECT_EQ(get_json(client, "/v1/jobs").at("jobs").size(), 1u);
}

TEST(ServerApi, ListsJobsNewestFirstWithAStatusFilterAndPagination) {
  TestServer server;
  auto client = server.client();
  std::vector<std::string> ids;
  for (int i = 0; i < 5; ++i) ids.push_back(submit(client, small_spec(4, 2, 0.02)));
  for (const auto& id : ids) wait_until_finished(client, id);

  std::vector<std::string> seen;
  std::string next = "/v1/jobs?limit=2";
  int pages = 0;
  while (!next.empty() && pages < 10) {
    const json page = get_json(client, next);
    EXPECT_LE(page.at("jobs").size(), 2u);
    for (const json& j : page.at("jobs")) {
      seen.push_back(j.at("id"));
      EXPECT_FALSE(j.contains("spec"));  // lists leave the spec out
    }
    next = page.at("next").is_null() ? "" : page.at("next").get<std::string>();
    ++pages;
  }
  EXPECT_EQ(pages, 3);
  EXPECT_EQ(seen, std::vector<std::string>(ids.rbegin(), ids.rend()));
  EXPECT_EQ(get_json(client, "/v1/jobs?status=succeeded").at("jobs").size(), 5u);
  EXPECT_EQ(get_json(client, "/v1/jobs?status=running").at("jobs").size(), 0u);
  const json filtered = get_json(client, "/v1/jobs?status=succeeded&limit=4");
  EXPECT_EQ(filtered.at("next"), "/v1/jobs?limit=4&status=succeeded&cursor=" + ids[1]);
}

TEST(ServerApi, TheResultIs409UntilTheJobHasFinished) {
  TestServer server;
  auto client = server.client();
  const std::string id = submit(client, small_spec(4, 1000, 0.1));
  const auto early = client.Get(("/v1/jobs/" + id + "/result").c_str());
  ASSERT_TRUE(early);
  EXPECT_EQ(early->status, 409);
  EXPECT_EQ(json::parse(early->body).at("error").at("code"), "job_not_finished");
  // Cancelled once it has run an iteration (a job cancelled while queued has no result).
  wait_for_job(client, id, [](const json& j) {
    return j.at("status") == "running" && j.at("progress").at("iteration").get<int>() >= 1;
  });
  client.Delete(("/v1/jobs/" + id).c_str());
  wait_until_finished(client, id);
  const auto late = client.Get(("/v1/jobs/" + id + "/result").c_str());
  ASSERT_TRUE(late);
  EXPECT_EQ(late->status, 200);
}

TEST(ServerApi, AJobWhoseSimulationsAllFailEndsFailedWithAReason) {
  TestServer server;
  auto client = server.client();
  const std::string id = submit(client, json::parse(R"({
    "controller": {"type": "pid", "gains": {"kp": -1000, "ki": 0, "kd": 0}},
    "simulation": {"duration": 0.4},
    "tuner": {"tune": ["kp"], "bounds": {"kp": [-3000, -1000]}, "particles": 4, "iterations": 3}})"));
  const json job = wait_until_finished(client, id);
  EXPECT_EQ(job.at("status"), "failed");
  EXPECT_EQ(job.at("error").at("code"), "simulation_failed");
  const json result = get_json(client, "/v1/jobs/" + id + "/result");
  EXPECT_EQ(result.at("status"), "stroke_limit");
}

TEST(ServerApi, SimulateAndZieglerNicholsAnswerSynchronouslyWithinTheBudget) {
  TestServer server;
  auto client = server.client();
  const std::string body =
      R"({"controller": {"type": "pid", "gains": {"kp": 1020, "ti": 0.015, "td": 0.0038}}})";
  const auto sim = post_json(client, "/v1/simulate", body);
  ASSERT_TRUE(sim);
  EXPECT_EQ(sim->status, 200);
  // What `ehatune simulate` prints for the same spec.
  EXPECT_EQ(json::parse(sim->body), wire::to_json(run_simulation(wire::parse_job_spec_text(body))));

  const auto zn = post_json(client, "/v1/ziegler-nichols", "{}");
  ASSERT_TRUE(zn);
  EXPECT_EQ(zn->status, 200);
  const json z = json::parse(zn->body);
  EXPECT_TRUE(z.at("found").get<bool>());
  EXPECT_EQ(z, wire::to_json(run_ziegler_nichols(JobSpec{})));

  const auto big = post_json(client, "/v1/simulate", R"({"simulation": {"duration": 60}})");
  ASSERT_TRUE(big);
  EXPECT_EQ(big->status, 400);
  EXPECT_EQ(json::parse(big->body).at("error").at("code"), "over_limit");
  EXPECT_EQ(json::parse(big->body).at("error").at("path"), "/simulation/step");
}

TEST(ServerApi, HealthReadinessMetricsAndOneAccessLogLinePerRequest) {
  TestServer server;
  auto client = server.client();
  EXPECT_EQ(get_json(client, "/healthz"), json({{"status", "ok"}}));
  EXPECT_EQ(get_json(client, "/readyz"), json({{"status", "ready"}}));
  const std::string id = submit(client, small_spec(4, 3));
  wait_until_finished(client, id);
  client.Get("/v1/nowhere");
  const std::vector<std::string> expected{
      "ehatune_jobs{status=\"succeeded\"} 1",
      "ehatune_jobs{status=\"queued\"} 0",
      "ehatune_queue_depth 0",
      "ehatune_running_jobs 0",
      "ehatune_evaluations_total 12",
      "# TYPE ehatune_plant_steps_total counter",
      "ehatune_http_requests_total{method=\"POST\",route=\"/v1/jobs\",status=\"201\"} 1",
      "ehatune_http_requests_total{method=\"GET\",route=\"unmatched\",status=\"404\"} 1",
      "ehatune_http_request_duration_seconds_bucket{route=\"/healthz\",le=\"+Inf\"} 1",
      "ehatune_http_request_duration_seconds_count{route=\"/readyz\"} 1"};
  // A request is counted once its answer has been sent, so the latest may show a moment later.
  std::string m;
  const auto all_there = [&] {
    return std::all_of(expected.begin(), expected.end(),
                       [&](const std::string& line) { return m.find(line) != std::string::npos; });
  };
  for (int attempt = 0; attempt < 200 && !all_there(); ++attempt) {
    const auto metrics = client.Get("/metrics");
    ASSERT_TRUE(metrics);
    EXPECT_EQ(metrics->status, 200);
    EXPECT_EQ(metrics->get_header_value("Content-Type"),
              "text/plain; version=0.0.4; charset=utf-8");
    m = metrics->body;
    if (!all_there()) std::this_thread::sleep_for(5ms);
  }
  for (const std::string& line : expected) {
    EXPECT_NE(m.find(line), std::string::npos) << line << "\n" << m;
  }
  server.stop();
  std::istringstream log(server.access_log());
  std::string line;
  std::size_t lines = 0;
  bool saw_404 = false;
  while (std::getline(log, line)) {
    const json entry = json::parse(line);
    for (const char* key :
         {"time", "method", "path", "route", "status", "duration_ms", "bytes", "remote"}) {
      EXPECT_TRUE(entry.contains(key)) << key << " in " << line;
    }
    if (entry.at("status") == 404) saw_404 = entry.at("path") == "/v1/nowhere";
    ++lines;
  }
  EXPECT_GE(lines, 6u);  // healthz, readyz, submit, polls, 404, metrics
  EXPECT_TRUE(saw_404);
}

TEST(ServerApi, ShutdownCancelsRunningJobsKeepingTheirHistoryAndRefusesNewOnes) {
  TestServer server;
  auto client = server.client();
  const std::string id = submit(client, small_spec(4, 1000, 0.1));
  wait_for_job(client, id, [](const json& j) { return j.at("progress").at("iteration") >= 2; });
  std::thread stopper([&] { server.stop(); });
  stopper.join();
  const server::JobSummary job = *server.service().jobs().find(id);
  EXPECT_EQ(job.status, server::JobStatus::cancelled);
  EXPECT_GE(job.progress.iteration, 2u);
  EXPECT_EQ(server.service().jobs().history(id, 0)->size(), job.progress.iteration);
  EXPECT_FALSE(server.service().jobs().accepting());
  EXPECT_FALSE(client.Get("/healthz"));  // the listener is closed
}

}  // namespace
}  // namespace ehatune::test
