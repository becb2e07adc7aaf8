// Must-show 1: the paper job, POSTed as `{}`, runs to `succeeded`; its result matches the output
// of the real `ehatune tune` of the same spec bit for bit (all but elapsed_seconds); its history
// has one entry per iteration. Runs the 1.5e8-step job twice (about 11 s each on two threads).

#include <cstdio>
#include <fstream>
#include <memory>

#include "server_test_support.hpp"

#ifndef EHATUNE_BINARY
#error "EHATUNE_BINARY must name the ehatune executable"
#endif

namespace ehatune::test {
namespace {

/// Runs a shell command and returns its standard output.
std::string run_command(const std::string& command, int* status) {
  std::unique_ptr<FILE, int (*)(FILE*)> pipe(popen(command.c_str(), "r"), pclose);
  std::string out;
  char buffer[65536];
  while (const std::size_t n = std::fread(buffer, 1, sizeof buffer, pipe.get()))
    out.append(buffer, n);
  *status = pclose(pipe.release());
  return out;
}

double seconds_since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

TEST(ServerPaperJob, ThePaperJobMatchesEhatuneTuneBitForBit) {
  json served;
  double served_seconds = 0.0;
  {
    TestServer server;  // two threads
    auto client = server.client();
    const auto start = std::chrono::steady_clock::now();
    const auto r = post_json(client, "/v1/jobs", "{}");
    ASSERT_TRUE(r);
    ASSERT_EQ(r->status, 201);
    const std::string id = json::parse(r->body).at("id");
    // Wait on the event stream (no polling competes for the two cores): it ends with the job.
    std::size_t iteration_events = 0;
    std::string stream;
    const auto events =
        client.Get(("/v1/jobs/" + id + "/events").c_str(), [&](const char* data, std::size_t n) {
          stream.append(data, n);
          return true;
        });
    served_seconds = seconds_since(start);
    ASSERT_TRUE(events);
    for (auto at = stream.find("event: iteration"); at != std::string::npos;
         at = stream.find("event: iteration", at + 1)) {
      ++iteration_events;
    }
    EXPECT_EQ(iteration_events, 100u);
    EXPECT_NE(stream.find("event: end"), std::string::npos);
    const json job = get_json(client, "/v1/jobs/" + id);
    ASSERT_EQ(job.at("status"), "succeeded") << job.dump();
    EXPECT_EQ(job.at("progress").at("iteration"), 100);
    served = get_json(client, "/v1/jobs/" + id + "/result");
    const json history = get_json(client, "/v1/jobs/" + id + "/history");
    ASSERT_EQ(history.at("history").size(), 100u);
    EXPECT_EQ(history.at("history"), served.at("history"));
    for (std::size_t i = 0; i < 100; ++i)
      EXPECT_EQ(history.at("history")[i].at("iteration"), i + 1);
  }

  const std::string spec_path = ::testing::TempDir() + "ehatune_paper_spec.json";
  std::ofstream(spec_path) << "{}";
  int status = 0;
  const auto start = std::chrono::steady_clock::now();
  const std::string out =
      run_command(std::string(EHATUNE_BINARY) + " tune --quiet --threads 2 " + spec_path, &status);
  const double cli_seconds = seconds_since(start);
  ASSERT_EQ(status, 0);
  json expected = json::parse(out);

  std::printf(
      "paper job: %.2f s through the server, %.2f s with ehatune tune (elapsed_seconds %.2f vs "
      "%.2f)\n",
      served_seconds, cli_seconds, served.at("elapsed_seconds").get<double>(),
      expected.at("elapsed_seconds").get<double>());
  served.erase("elapsed_seconds");
  expected.erase("elapsed_seconds");
  EXPECT_EQ(served.size(), expected.size());
  for (const auto& [key, value] : expected.items()) {
    EXPECT_EQ(served.at(key), value) << "field " << key;
  }
  EXPECT_EQ(served, expected);
}

}  // namespace
}  // namespace ehatune::test
