#pragma once
// Helpers for the tests that run the real `ehatune` binary through the shell: its exit codes, a
// scratch directory per test, running a command with its output captured in files, and reading
// that output back.

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <string>

namespace ehatune::test {

// Exit codes of cli/command_line.hpp (kept literal: a script sees these numbers).
constexpr int kOk = 0;
constexpr int kJobFailed = 1;
constexpr int kBadUsage = 2;
constexpr int kUnreachable = 3;
constexpr int kDetached = 130;

inline std::string read_file(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

/// `s` as one shell word, in single quotes.
inline std::string quote(const std::string& s) {
  std::string out = "'";
  for (char ch : s) out += ch == '\'' ? std::string("'\\''") : std::string(1, ch);
  return out + "'";
}

struct RunResult {
  int exit_code = -1;  ///< -1 when killed by a signal
  std::string out;
  std::string err;
  double seconds = 0.0;
};

/// Runs a shell command that writes its stdout to `out` (and stderr to `err`, unless empty);
/// reads them afterwards.
inline RunResult run_shell(const std::string& command, const std::filesystem::path& out,
                           const std::filesystem::path& err) {
  const auto t0 = std::chrono::steady_clock::now();
  const int status = std::system(command.c_str());
  RunResult r;
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (status != -1 && WIFEXITED(status)) r.exit_code = WEXITSTATUS(status);
  r.out = read_file(out);
  if (!err.empty()) r.err = read_file(err);
  return r;
}

/// stdout as JSON (fails the test when it is not).
inline nlohmann::json stdout_json(const RunResult& r) {
  try {
    return nlohmann::json::parse(r.out);
  } catch (const nlohmann::json::exception& e) {
    ADD_FAILURE() << "stdout is not JSON (" << e.what() << "):\n"
                  << r.out << "\nstderr:\n"
                  << r.err;
    return nlohmann::json();
  }
}

/// A fixture with a scratch directory for each test (removed afterwards) and no EHATUNE_URL or
/// EHATUNE_TOKEN from the environment.
class CliFixture : public ::testing::Test {
 protected:
  void SetUp() override {
    ::unsetenv("EHATUNE_URL");
    ::unsetenv("EHATUNE_TOKEN");
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = std::filesystem::temp_directory_path() /
           ("ehatune_" + std::string(info->test_suite_name()) + "_" + std::to_string(::getpid()) +
            "_" + info->name());
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override {
    std::error_code ignored;
    std::filesystem::remove_all(dir_, ignored);
  }

  /// Writes `text` to a file in the scratch directory; returns its path.
  [[nodiscard]] std::string write(const std::string& name, const std::string& text) const {
    const std::filesystem::path path = dir_ / name;
    std::ofstream(path, std::ios::binary) << text;
    return path.string();
  }

  std::filesystem::path dir_;
};

}  // namespace ehatune::test
