// `ehatune paper --url` runs the paper experiment through the service (ZN, the PSO job, the
// simulations of Table II) and must print exactly what `ehatune paper` computes here: the same
// engine, the same seed. One full paper run each way (about 11 s each on two cores).

#include <filesystem>

#include "cli_test_support.hpp"
#include "server_test_support.hpp"

#ifndef EHATUNE_BINARY
#error "EHATUNE_BINARY must name the ehatune executable"
#endif

namespace ehatune::test {
namespace {

namespace fs = std::filesystem;

RunResult run(const std::string& args) {
  const fs::path dir = fs::temp_directory_path();
  const std::string tag = std::to_string(::getpid());
  const fs::path out = dir / ("ehatune_paper_" + tag + ".out");
  const fs::path err = dir / ("ehatune_paper_" + tag + ".err");
  const RunResult r = run_shell(quote(EHATUNE_BINARY) + " " + args + " >" + quote(out.string()) +
                                    " 2>" + quote(err.string()) + " </dev/null",
                                out, err);
  fs::remove(out);
  fs::remove(err);
  return r;
}

json without_pso_elapsed(json j) {
  j["pso"].erase("elapsed_seconds");
  return j;
}

TEST(PaperThroughTheService, SameNumbersAsTheLocalRun) {
  ::unsetenv("EHATUNE_URL");
  const RunResult local = run("paper --json --quiet --local");
  ASSERT_EQ(local.exit_code, 0) << local.err;
  TestServer server;
  const RunResult remote = run("paper --json --url " + server.base_url());
  ASSERT_EQ(remote.exit_code, 0) << remote.err;
  const json l = json::parse(local.out);
  const json r = json::parse(remote.out);
  EXPECT_EQ(without_pso_elapsed(r), without_pso_elapsed(l));
  ASSERT_EQ(r["rows"].size(), 4U);
  EXPECT_EQ(r["rows"][2]["name"], "SMC+PSO");
  EXPECT_EQ(r["pso"]["evaluations"], 3000);
  // Table II's ordering on the reference rig (README): SMC+PSO < SMC+ZN < PID+ZN.
  EXPECT_LT(r["rows"][2]["rmse"].get<double>(), r["rows"][1]["rmse"].get<double>());
  EXPECT_LT(r["rows"][1]["rmse"].get<double>(), r["rows"][0]["rmse"].get<double>());
  // It went through the service: ZN, one job, three simulations.
  EXPECT_NE(remote.err.find("submitted job-1: PSO 30 particles x 100 iterations, seed 1"),
            std::string::npos)
      << remote.err;
  EXPECT_NE(remote.err.find("job-1 succeeded: 100/100 iterations, 3000 evaluations"),
            std::string::npos)
      << remote.err;
  server.stop();
  const std::string log = server.access_log();
  EXPECT_NE(log.find("\"/v1/ziegler-nichols\""), std::string::npos);
  EXPECT_NE(log.find("\"/v1/jobs\""), std::string::npos);
  std::size_t simulations = 0;
  for (auto at = log.find("\"path\":\"/v1/simulate\""); at != std::string::npos;
       at = log.find("\"path\":\"/v1/simulate\"", at + 1)) {
    ++simulations;
  }
  EXPECT_EQ(simulations, 3U) << log;
}

}  // namespace
}  // namespace ehatune::test
