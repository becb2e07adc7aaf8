#pragma once
// The real `ehatune` binary as a child process: stdout on a pipe (read line by line), stderr in
// a file, environment without the caller's EHATUNE_* variables plus the ones a test gives.
// Killed with SIGKILL on scope exit if still running.

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <fstream>
#include <regex>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "server_test_support.hpp"

#ifndef EHATUNE_BINARY
#error "EHATUNE_BINARY must name the ehatune executable"
#endif

extern char** environ;

namespace ehatune::test {

class EhatuneProcess {
 public:
  /// Starts `ehatune ARGS...` with the environment minus EHATUNE_* plus `env` ("NAME=value").
  EhatuneProcess(const std::vector<std::string>& args, const std::vector<std::string>& env = {}) {
    static std::atomic<int> counter{0};
    log_path_ = ::testing::TempDir() + "ehatune_child_" + std::to_string(::getpid()) + "_" +
                std::to_string(counter++) + ".log";
    int out[2];
    if (::pipe(out) != 0) throw std::runtime_error("pipe");
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_adddup2(&actions, out[1], STDOUT_FILENO);
    posix_spawn_file_actions_addclose(&actions, out[0]);
    posix_spawn_file_actions_addopen(&actions, STDERR_FILENO, log_path_.c_str(),
                                     O_WRONLY | O_CREAT | O_TRUNC, 0644);
    std::vector<std::string> argv_s{EHATUNE_BINARY};
    argv_s.insert(argv_s.end(), args.begin(), args.end());
    std::vector<char*> argv;
    for (auto& a : argv_s) argv.push_back(a.data());
    argv.push_back(nullptr);
    std::vector<std::string> env_s;
    for (char** e = environ; *e; ++e) {
      if (!std::string(*e).starts_with("EHATUNE_")) env_s.emplace_back(*e);
    }
    env_s.insert(env_s.end(), env.begin(), env.end());
    std::vector<char*> envp;
    for (auto& e : env_s) envp.push_back(e.data());
    envp.push_back(nullptr);
    const int rc = posix_spawn(&pid_, EHATUNE_BINARY, &actions, nullptr, argv.data(), envp.data());
    posix_spawn_file_actions_destroy(&actions);
    ::close(out[1]);
    if (rc != 0) {
      ::close(out[0]);
      throw std::runtime_error("posix_spawn");
    }
    out_ = out[0];
  }
  ~EhatuneProcess() {
    if (pid_ > 0) {
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, nullptr, 0);
    }
    ::close(out_);
    std::remove(log_path_.c_str());
  }
  EhatuneProcess(const EhatuneProcess&) = delete;
  EhatuneProcess& operator=(const EhatuneProcess&) = delete;

  /// Reads stdout until a line matches `pattern` or the timeout passes; returns that line.
  std::string read_line_matching(const std::regex& pattern,
                                 std::chrono::milliseconds timeout = std::chrono::seconds(30)) {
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

  /// All of stdout until the process closes it.
  std::string read_all(std::chrono::milliseconds timeout = std::chrono::seconds(120)) {
    read_line_matching(std::regex("$^never"), timeout);
    return seen_ + buffer_;
  }

  /// Waits for the exit; its status, or -1 on timeout or a death by signal.
  int wait(std::chrono::milliseconds timeout = std::chrono::seconds(60)) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < deadline) {
      int status = 0;
      if (::waitpid(pid_, &status, WNOHANG) == pid_) {
        pid_ = -1;
        return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    return -1;
  }

  /// SIGKILL, and reaps it.
  void kill9() {
    ::kill(pid_, SIGKILL);
    ::waitpid(pid_, nullptr, 0);
    pid_ = -1;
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

/// The port of an `ehatune serve: listening on http://HOST:PORT` line, or -1.
inline int listening_port(const std::string& line) {
  std::smatch m;
  const std::regex port(R"(listening on http://[^:]+:(\d+))");
  return std::regex_search(line, m, port) ? std::stoi(m[1]) : -1;
}

/// `ehatune serve` on a database, listening on a free loopback port.
class ServeOnDatabase {
 public:
  ServeOnDatabase(const std::string& db, std::vector<std::string> more = {},
                  const std::vector<std::string>& env = {})
      : process_(
            [&] {
              std::vector<std::string> a{"serve", "--host", "127.0.0.1", "--port", "0", "--db", db};
              a.insert(a.end(), more.begin(), more.end());
              return a;
            }(),
            env) {
    const std::string line = process_.read_line_matching(std::regex("listening on"));
    port_ = listening_port(line);
  }
  [[nodiscard]] int port() const { return port_; }
  [[nodiscard]] EhatuneProcess& process() { return process_; }
  [[nodiscard]] httplib::Client client() const {
    httplib::Client c("127.0.0.1", port_);
    c.set_connection_timeout(5);
    c.set_read_timeout(60);
    return c;
  }

 private:
  EhatuneProcess process_;
  int port_ = -1;
};

}  // namespace ehatune::test
