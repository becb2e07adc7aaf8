// Must-show 6: every curl example of the README's "HTTP API" section runs, as written, against a
// real server: each `curl ` line of its
// ```sh blocks, in order, with the base URL pointed at the test server, exits 0.

#include <cstdio>
#include <fstream>
#include <memory>
#include <sstream>

#include "server_test_support.hpp"

#ifndef EHATUNE_SOURCE_DIR
#error "EHATUNE_SOURCE_DIR must name the source tree"
#endif

namespace ehatune::test {
namespace {

std::string read_file(const std::string& path) {
  std::ifstream in(path);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

/// The lines of the section headed "HTTP API" (any level), up to the next heading of the same or
/// a higher level; empty when there is none.
std::vector<std::string> section(const std::string& markdown, const std::string& title) {
  std::istringstream in(markdown);
  std::string line;
  std::vector<std::string> out;
  std::size_t level = 0;
  bool fenced = false;
  while (std::getline(in, line)) {
    if (line.starts_with("```")) fenced = !fenced;
    const std::size_t hashes = line.find_first_not_of('#');
    const bool heading =
        !fenced && hashes != std::string::npos && hashes > 0 && line[hashes] == ' ';
    if (heading && level == 0 && line.substr(hashes + 1) == title) {
      level = hashes;
      continue;
    }
    if (level == 0) continue;
    if (heading && hashes <= level) break;
    out.push_back(line);
  }
  return out;
}

/// Lines starting with `curl ` inside ```sh blocks.
std::vector<std::string> curl_lines(const std::vector<std::string>& lines) {
  std::vector<std::string> out;
  bool in_sh = false;
  for (const std::string& line : lines) {
    if (line.starts_with("```")) {
      in_sh = !in_sh && (line == "```sh" || line == "```shell" || line == "```bash");
      continue;
    }
    if (in_sh && line.starts_with("curl ")) out.push_back(line);
  }
  return out;
}

std::string replace_all(std::string s, const std::string& from, const std::string& to) {
  for (auto at = s.find(from); at != std::string::npos; at = s.find(from, at + to.size())) {
    s.replace(at, from.size(), to);
  }
  return s;
}

/// Runs a command with /bin/sh; returns its exit status and output.
int run_shell(const std::string& command, std::string& output) {
  const std::string quoted = "'" + replace_all(command, "'", "'\\''") + "'";
  std::unique_ptr<FILE, int (*)(FILE*)> pipe(popen(("/bin/sh -c " + quoted + " 2>&1").c_str(), "r"),
                                             pclose);
  char buffer[65536];
  while (const std::size_t n = std::fread(buffer, 1, sizeof buffer, pipe.get()))
    output.append(buffer, n);
  const int status = pclose(pipe.release());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

TEST(ReadmeCurl, EveryCurlExampleOfTheHttpApiSectionRunsAsWritten) {
  const std::string source = EHATUNE_SOURCE_DIR "/README.md";
  const std::vector<std::string> lines = section(read_file(source), "HTTP API");
  const std::vector<std::string> commands = curl_lines(lines);
  ASSERT_GE(commands.size(), 10u) << "no HTTP API section with curl examples in " << source;

  TestServer server;
  for (const std::string& line : commands) {
    const std::string command = replace_all(line, "http://127.0.0.1:8080", server.base_url());
    std::string output;
    const int status = run_shell(command, output);
    EXPECT_EQ(status, 0) << source << ": " << line << "\n" << output.substr(0, 2000);
  }
  // The session ends with job-1 done and job-2 cancelled.
  auto client = server.client();
  EXPECT_EQ(get_json(client, "/v1/jobs/job-1").at("status"), "succeeded");
  EXPECT_EQ(wait_until_finished(client, "job-2").at("status"), "cancelled");
}

}  // namespace
}  // namespace ehatune::test
