// Sustained load on the real `ehatune serve` with its SQLite store: 200 small jobs (2-4
// particles, 2-3 iterations, 0.02 s runs) submitted at an even pace over a window, on two
// threads. All must end `succeeded` with the result `ehatune tune` gives for the same spec, and
// the database must hold all of them, unchanged, after a restart.
//
// The window is a minute, as the issue asks (the test mostly waits, so it overlaps the rest of
// the suite); EHATUNE_LOAD_WINDOW_SECONDS overrides it (e.g. 20 for three times the rate).

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>

#include "serve_process.hpp"
#include "server_test_support.hpp"
#include "store_test_support.hpp"

namespace ehatune::test {
namespace {

using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

constexpr int kJobs = 200;

json load_spec(int i) {
  return json{{"name", "load " + std::to_string(i)},
              {"simulation", {{"duration", 0.02}}},
              {"tuner", {{"particles", 2 + i % 3}, {"iterations", 2 + i % 2}, {"seed", i + 1}}}};
}

double window_seconds() {
  if (const char* w = std::getenv("EHATUNE_LOAD_WINDOW_SECONDS")) return std::atof(w);
  return 60.0;
}

/// Every job of the server, newest first, following `next`.
std::vector<json> all_jobs(httplib::Client& c) {
  std::vector<json> out;
  std::string path = "/v1/jobs?limit=100";
  for (;;) {
    const json page = body_of(c.Get(path.c_str()));
    for (const json& j : page.at("jobs")) out.push_back(j);
    if (page.at("next").is_null()) return out;
    path = page.at("next").get<std::string>();
  }
}

TEST(StoreLoad, TwoHundredJobsOverAWindowAllSucceedAndSurviveARestart) {
  TempDir dir;
  const std::string db = dir.file("jobs.db");
  const double window = window_seconds();
  const std::vector<std::string> flags{"--threads",     "2",  "--max-running-jobs", "2",
                                       "--queue-limit", "256"};
  std::map<std::string, json> results;
  std::map<std::string, json> jobs;
  {
    ServeOnDatabase serve(db, flags);
    ASSERT_GT(serve.port(), 0) << serve.process().log();
    auto client = serve.client();
    const auto start = Clock::now();
    std::vector<std::string> ids;
    for (int i = 0; i < kJobs; ++i) {
      std::this_thread::sleep_until(start + std::chrono::duration_cast<Clock::duration>(
                                                std::chrono::duration<double>(window * i / kJobs)));
      ids.push_back(submit(client, load_spec(i)));
      ASSERT_FALSE(ids.back().empty()) << "job " << i;
    }
    const auto submitted = Clock::now();
    // All finish (bounded by count and time).
    const auto deadline = submitted + 120s;
    std::size_t succeeded = 0;
    while (Clock::now() < deadline) {
      succeeded = 0;
      for (const json& j : all_jobs(client)) succeeded += j.at("status") == "succeeded";
      if (succeeded == static_cast<std::size_t>(kJobs)) break;
      std::this_thread::sleep_for(100ms);
    }
    const auto done = Clock::now();
    ASSERT_EQ(succeeded, static_cast<std::size_t>(kJobs));
    for (int i = 0; i < kJobs; ++i) {
      const json job = body_of(client.Get(("/v1/jobs/" + ids[i]).c_str()));
      ASSERT_EQ(job.at("status"), "succeeded") << job.dump();
      jobs[ids[i]] = job;
      json result = body_of(client.Get(("/v1/jobs/" + ids[i] + "/result").c_str()));
      results[ids[i]] = result;
      result.erase("elapsed_seconds");
      EXPECT_EQ(result, reference_result(wire::parse_job_spec(load_spec(i)))) << ids[i];
    }
    std::cout << "  " << kJobs << " jobs submitted over "
              << std::chrono::duration<double>(submitted - start).count() << " s, all succeeded "
              << std::chrono::duration<double>(done - submitted).count()
              << " s after the last submission; database " << std::filesystem::file_size(db) / 1024
              << " KiB\n";
    serve.process().signal(SIGTERM);
    EXPECT_EQ(serve.process().wait(), 0);
  }
  ServeOnDatabase serve(db, flags);
  auto client = serve.client();
  const std::vector<json> after = all_jobs(client);
  ASSERT_EQ(after.size(), static_cast<std::size_t>(kJobs));
  for (const json& j : after) {
    const std::string id = j.at("id");
    EXPECT_EQ(body_of(client.Get(("/v1/jobs/" + id).c_str())), jobs.at(id)) << id;
    EXPECT_EQ(body_of(client.Get(("/v1/jobs/" + id + "/result").c_str())), results.at(id)) << id;
  }
}

}  // namespace
}  // namespace ehatune::test
