// `ehatune serve` as a process: settings from environment variables and flags (flags win), the
// bound address on stdout, graceful shutdown on SIGTERM/SIGINT with exit status 0 and running
// jobs cancelled, the access log on stderr, and bad settings refused with exit status 2.

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>

#include <fstream>
#include <regex>

#include "server_test_support.hpp"

#ifndef EHATUNE_BINARY
#error "EHATUNE_BINARY must name the ehatune executable"
#endif

extern char** environ;

namespace ehatune::test {
namespace {

/// A child `ehatune serve` with stdout on a pipe and stderr in a file.
class ServeProcess {
 public:
  ServeProcess(const std::vector<std::string>& args, const std::vector<std::string>& env)
      : log_path_(::testing::TempDir() + "ehatune_serve_" + std::to_string(::getpid()) + ".log") {
    int out[2];
    if (::pipe(out) != 0) throw std::runtime_error("pipe");
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_adddup2(&actions, out[1], STDOUT_FILENO);
    posix_spawn_file_actions_addclose(&actions, out[0]);
    posix_spawn_file_actions_addopen(&actions, STDERR_FILENO, log_path_.c_str(),
                                     O_WRONLY | O_CREAT | O_TRUNC, 0644);
    std::vector<std::string> argv_s{EHATUNE_BINARY, "serve"};
    argv_s.insert(argv_s.end(), args.begin(), args.end());
    std::vector<char*> argv;
    for (auto& a : argv_s) argv.push_back(a.data());
    argv.push_back(nullptr);
    std::vector<std::string> env_s;
    for (char** e = environ; *e; ++e) {
      if (!std::string(*e).starts_with("EHATUNE_")) env_s.emplace_back(*e);
    }
    // The job database in memory (a test's own EHATUNE_DB or --db wins): these tests see the
    // shutdown cancel running jobs, and leave no database in the default data directory.
    env_s.emplace_back("EHATUNE_DB=:memory:");
    env_s.insert(env_s.end(), env.begin(), env.end());
    std::vector<char*> envp;
    for (auto& e : env_s) envp.push_back(e.data());
    envp.push_back(nullptr);
    if (posix_spawn(&pid_, EHATUNE_BINARY, &actions, nullptr, argv.data(), envp.data()) != 0) {
      throw std::runtime_error("posix_spawn");
    }
    posix_spawn_file_actions_destroy(&actions);
    ::close(out[1]);
    out_ = out[0];
  }
  ~ServeProcess() {
    if (pid_ > 0) {
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, nullptr, 0);
    }
    ::close(out_);
    std::remove(log_path_.c_str());
  }

  /// Reads stdout until a line matches `pattern` or the timeout passes; returns that line.
  std::string read_line_matching(const std::regex& pattern,
                                 std::chrono::milliseconds timeout = 10s) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    for (;;) {
      for (auto nl = buffer_.find('\n'); nl != std::string::npos; nl = buffer_.find('\n')) {
        std::string line = buffer_.substr(0, nl);
        buffer_.erase(0, nl + 1);
        seen_ += line + "\n";
        if (std::regex_search(line, pattern)) return line;
      }
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
          deadline - std::chrono::steady_clock::now());
      if (left.count() <= 0) return {};
      pollfd p{out_, POLLIN, 0};
      if (::poll(&p, 1, static_cast<int>(left.count())) <= 0) return {};
      char chunk[4096];
      const ssize_t n = ::read(out_, chunk, sizeof chunk);
      if (n <= 0) return {};
      buffer_.append(chunk, static_cast<std::size_t>(n));
    }
  }

  /// Waits for the process to exit; its exit status, or -1 on timeout or a signal death.
  int wait(std::chrono::milliseconds timeout = 30s) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < deadline) {
      int status = 0;
      if (::waitpid(pid_, &status, WNOHANG) == pid_) {
        pid_ = -1;
        return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
      }
      std::this_thread::sleep_for(5ms);
    }
    return -1;
  }

  void signal(int s) const { ::kill(pid_, s); }
  [[nodiscard]] std::string log() const {
    std::ifstream in(log_path_);
    std::ostringstream text;
    text << in.rdbuf();
    return text.str();
  }
  [[nodiscard]] const std::string& seen() const { return seen_; }

 private:
  std::string log_path_;
  pid_t pid_ = -1;
  int out_ = -1;
  std::string buffer_;
  std::string seen_;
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
