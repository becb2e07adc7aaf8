// `ehatune serve` as a process: settings from environment variables and flags (flags win), the
// bound address on stdout, graceful shutdown on SIGTERM/SIGINT with exit status 0 and running
// jobs cancelled, the access log on stderr, and bad settings refused with exit status 2.

#include <signal.h>

#include <regex>

#include "serve_process.hpp"
#include "server_test_support.hpp"

namespace ehatune::test {
namespace {

/// A child `ehatune serve ARGS` with its job database in memory (a test's own --db wins): these
/// tests see the shutdown cancel running jobs, and leave no database in the default data directory.
class ServeProcess : public EhatuneProcess {
 public:
  ServeProcess(const std::vector<std::string>& args, const std::vector<std::string>& env)
      : EhatuneProcess(with_command(args), with_memory_db(env)) {}

 private:
  static std::vector<std::string> with_command(const std::vector<std::string>& args) {
    std::vector<std::string> all{"serve"};
    all.insert(all.end(), args.begin(), args.end());
    return all;
  }
  static std::vector<std::string> with_memory_db(const std::vector<std::string>& env) {
    std::vector<std::string> all{"EHATUNE_DB=:memory:"};
    all.insert(all.end(), env.begin(), env.end());
    return all;
  }
};

int port_of(const std::string& listening_line) {
  std::smatch m;
  const std::regex port(R"(http://127\.0\.0\.1:(\d+))");
  return std::regex_search(listening_line, m, port) ? std::stoi(m[1]) : -1;
}

TEST(ServeCommand, TakesSettingsFromTheEnvironmentAndFlagsAndStopsGracefullyOnSigterm) {
  ServeProcess serve({"--threads", "2", "--queue-limit", "5"},
                     {"EHATUNE_PORT=0", "EHATUNE_THREADS=1", "EHATUNE_MAX_RUNNING_JOBS=3"});
  const std::string listening = serve.read_line_matching(std::regex("listening on"));
  ASSERT_FALSE(listening.empty()) << serve.seen() << serve.log();
  EXPECT_NE(listening.find("(threads 2, max running jobs 3, queue limit 5)"), std::string::npos)
      << listening;
  const int port = port_of(listening);
  ASSERT_GT(port, 0);

  httplib::Client client("127.0.0.1", port);
  client.set_read_timeout(30);
  const std::string id = submit(client, small_spec(4, 10000, 0.1));
  wait_for_job(client, id, [](const json& j) { return j.at("progress").at("iteration") >= 1; });

  serve.signal(SIGTERM);
  EXPECT_FALSE(serve.read_line_matching(std::regex("SIGTERM received")).empty()) << serve.seen();
  const std::string stopped = serve.read_line_matching(std::regex("stopped"));
  EXPECT_NE(stopped.find("cancelled 1 running and 0 queued job(s)"), std::string::npos) << stopped;
  EXPECT_EQ(serve.wait(), 0);

  // One JSON line per request on stderr.
  std::istringstream log(serve.log());
  std::string line;
  std::size_t requests = 0;
  while (std::getline(log, line)) {
    const json entry = json::parse(line);
    EXPECT_TRUE(entry.contains("method") && entry.contains("status") &&
                entry.contains("duration_ms"));
    ++requests;
  }
  EXPECT_GE(requests, 2u);
}

TEST(ServeCommand, StopsOnSigintToo) {
  ServeProcess serve({"--port", "0", "--threads", "1"}, {});
  const std::string listening = serve.read_line_matching(std::regex("listening on"));
  ASSERT_FALSE(listening.empty()) << serve.seen();
  serve.signal(SIGINT);
  EXPECT_FALSE(serve.read_line_matching(std::regex("SIGINT received")).empty()) << serve.seen();
  EXPECT_EQ(serve.wait(), 0);
}

TEST(ServeCommand, RefusesBadSettingsWithExitStatus2) {
  for (const auto& [args, env] :
       std::vector<std::pair<std::vector<std::string>, std::vector<std::string>>>{
           {{"--port", "99999"}, {}},
           {{"--max-running-jobs", "0"}, {}},
           {{"--threads", "many"}, {}},
           {{"--bogus", "1"}, {}},
           {{}, {"EHATUNE_QUEUE_LIMIT=-1"}},
           {{}, {"EHATUNE_PORT=http"}},
       }) {
    ServeProcess serve(args, env);
    EXPECT_EQ(serve.wait(), 2) << (args.empty() ? env[0] : args[0]);
    EXPECT_FALSE(serve.log().empty());
  }
}

}  // namespace
}  // namespace ehatune::test
