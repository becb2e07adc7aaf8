// The real `ehatune serve` on a database file, killed with SIGKILL in the middle of a PSO job and
// started again on the same file: the job finishes, and its result (gains, cost, metrics, trace,
// history, evaluations) and its history are bit-identical to `ehatune tune` of the same spec and
// seed, except elapsed_seconds. Two kill points (early and late), once with a checkpoint cadence
// of 4 (the iterations after the checkpoint run again), once with SIGTERM (the graceful stop
// keeps the job running instead of cancelling it). Then: finished jobs, their history and
// results survive a kill -9 and a clean restart unchanged.

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "serve_process.hpp"
#include "server_test_support.hpp"
#include "store_test_support.hpp"

namespace ehatune::test {
namespace {

using namespace std::chrono_literals;

/// About a second of work on two threads, 30 iterations of ~30 ms.
const json kSpec = {{"name", "crash test"},
                    {"simulation", {{"duration", 0.5}}},
                    {"tuner", {{"particles", 8}, {"iterations", 30}, {"seed", 5}}}};

/// `ehatune tune` of kSpec (one thread), without elapsed_seconds; computed once.
const json& reference() {
  static const json r = [] {
    TempDir dir;
    const std::string path = dir.file("spec.json");
    write_bytes(path, kSpec.dump());
    EhatuneProcess tune({"tune", path, "--quiet", "--threads", "1"});
    const std::string out = tune.read_all();
    EXPECT_EQ(tune.wait(), 0) << tune.log();
    json j = json::parse(out);
    j.erase("elapsed_seconds");
    return j;
  }();
  return r;
}

json get(httplib::Client& c, const std::string& path) {
  const auto r = c.Get(path.c_str());
  if (!r) {
    ADD_FAILURE() << "GET " << path << ": " << httplib::to_string(r.error());
    return json();
  }
  return json::parse(r->body);
}

/// Polls until the job has done `iteration` iterations; returns the job then.
json wait_for_iteration(httplib::Client& c, const std::string& id, std::size_t iteration) {
  const auto deadline = std::chrono::steady_clock::now() + 60s;
  json job;
  do {
    job = get(c, "/v1/jobs/" + id);
    if (job.at("progress").at("iteration").get<std::size_t>() >= iteration) return job;
    std::this_thread::sleep_for(2ms);
  } while (std::chrono::steady_clock::now() < deadline);
  ADD_FAILURE() << id << " never reached iteration " << iteration << ": " << job.dump();
  return job;
}

json wait_finished(httplib::Client& c, const std::string& id) {
  const auto deadline = std::chrono::steady_clock::now() + 120s;
  json job;
  do {
    job = get(c, "/v1/jobs/" + id);
    if (is_finished(job)) return job;
    std::this_thread::sleep_for(10ms);
  } while (std::chrono::steady_clock::now() < deadline);
  ADD_FAILURE() << id << " never finished: " << job.dump();
  return job;
}

enum class Stop { kill9, sigterm };

/// Submits kSpec, stops the server at `stop_at` iterations, starts it again on the same
/// database and checks the finished job against the reference.
void interrupt_and_resume(std::size_t stop_at, Stop how, const std::vector<std::string>& flags) {
  const json& expected = reference();
  TempDir dir;
  const std::string db = dir.file("jobs.db");
  std::string id;
  std::size_t stopped_at = 0;
  {
    ServeOnDatabase serve(db, flags);
    ASSERT_GT(serve.port(), 0) << serve.process().seen() << serve.process().log();
    auto client = serve.client();
    id = submit(client, kSpec);
    const json job = wait_for_iteration(client, id, stop_at);
    stopped_at = job.at("progress").at("iteration").get<std::size_t>();
    if (how == Stop::kill9) {
      serve.process().kill9();
    } else {
      serve.process().signal(SIGTERM);
      const std::string line = serve.process().read_line_matching(std::regex("stopped"));
      EXPECT_NE(line.find("cancelled 0 running and 0 queued job(s); kept 1 running"),
                std::string::npos)
          << line;
      EXPECT_EQ(serve.process().wait(), 0);
    }
  }
  ASSERT_LT(stopped_at, 30u) << "the job finished before the server was stopped";

  ServeOnDatabase serve(db, flags);
  ASSERT_GT(serve.port(), 0) << serve.process().seen() << serve.process().log();
  EXPECT_NE(serve.process().seen().find("resumed 1, restarted 0, requeued 0"), std::string::npos)
      << serve.process().seen();
  auto client = serve.client();
  const json job = wait_finished(client, id);
  ASSERT_EQ(job.at("status"), "succeeded") << job.dump();
  EXPECT_FALSE(job.at("cancel_requested").get<bool>());
  EXPECT_EQ(job.at("progress").at("evaluations"), 240);
  json result = get(client, "/v1/jobs/" + id + "/result");
  result.erase("elapsed_seconds");
  EXPECT_EQ(result.at("gains"), expected.at("gains"));
  EXPECT_EQ(result.at("cost"), expected.at("cost"));
  EXPECT_EQ(result.at("history"), expected.at("history"));
  EXPECT_EQ(result, expected);  // everything else too: metrics, trace, evaluations, stop reason
  EXPECT_EQ(get(client, "/v1/jobs/" + id + "/history?since=0").at("history"),
            expected.at("history"));
  std::cout << "  stopped at iteration " << stopped_at << " of 30\n";
}

TEST(CrashResume, Kill9EarlyResumesBitIdentically) {
  interrupt_and_resume(3, Stop::kill9, {"--threads", "2"});
}

TEST(CrashResume, Kill9LateResumesBitIdentically) {
  interrupt_and_resume(20, Stop::kill9, {"--threads", "2"});
}

TEST(CrashResume, Kill9WithACheckpointEveryFourIterationsReRunsTheRest) {
  interrupt_and_resume(14, Stop::kill9, {"--threads", "2", "--checkpoint-every", "4"});
}

TEST(CrashResume, SigtermKeepsTheJobAndTheNextStartFinishesIt) {
  interrupt_and_resume(10, Stop::sigterm, {"--threads", "2"});
}

/// Everything the API says about the jobs of a server.
json snapshot(httplib::Client& c) {
  json out = json::object();
  out["list"] = get(c, "/v1/jobs?limit=100");
  for (const json& j : out["list"].at("jobs")) {
    const std::string id = j.at("id");
    out[id]["job"] = get(c, "/v1/jobs/" + id);
    out[id]["history"] = get(c, "/v1/jobs/" + id + "/history");
    const auto r = c.Get(("/v1/jobs/" + id + "/result").c_str());
    out[id]["result_status"] = r ? r->status : -1;
    out[id]["result"] = r ? json::parse(r->body) : json();
  }
  return out;
}

TEST(Persistence, FinishedJobsHistoryAndResultsSurviveRestartsUnchanged) {
  TempDir dir;
  const std::string db = dir.file("jobs.db");
  json before;
  {
    ServeOnDatabase serve(db, {"--threads", "2"});
    auto client = serve.client();
    const std::string ok = submit(client, small_spec(4, 5, 0.05));
    const std::string zn = submit(client, json{{"simulation", {{"duration", 0.1}}},
                                               {"tuner", {{"method", "ziegler_nichols"}}}});
    const std::string cancelled = submit(client, small_spec(4, 10000, 0.05));
    (void)submit(client, small_spec(2, 2, 0.02), {{"Idempotency-Key", "persist-1"}});
    wait_for_iteration(client, cancelled, 2);
    EXPECT_EQ(client.Delete(("/v1/jobs/" + cancelled).c_str())->status, 202);
    for (const std::string& id : {ok, zn, cancelled, std::string("job-4")}) {
      EXPECT_TRUE(is_finished(wait_finished(client, id)));
    }
    EXPECT_EQ(get(client, "/v1/jobs/" + ok).at("status"), "succeeded");
    EXPECT_EQ(get(client, "/v1/jobs/" + cancelled).at("status"), "cancelled");
    before = snapshot(client);
    serve.process().kill9();
  }
  {
    ServeOnDatabase serve(db);
    auto client = serve.client();
    EXPECT_EQ(snapshot(client), before);
    // The idempotency key still names its job.
    const auto again = post_json(client, "/v1/jobs", small_spec(2, 2, 0.02).dump(),
                                 {{"Idempotency-Key", "persist-1"}});
    EXPECT_EQ(again->status, 200);
    EXPECT_EQ(json::parse(again->body).at("id"), "job-4");
    serve.process().signal(SIGTERM);
    EXPECT_EQ(serve.process().wait(), 0);
  }
  ServeOnDatabase serve(db);
  auto client = serve.client();
  EXPECT_EQ(snapshot(client), before);
  EXPECT_EQ(submit(client, small_spec(2, 2, 0.02)), "job-5");
}

}  // namespace
}  // namespace ehatune::test
