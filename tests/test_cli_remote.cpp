// The `ehatune` executable against a real service (started in-process on an ephemeral loopback
// port): the service commands' plain output and exit codes in a pipe, the progress bar and the
// Ctrl-C prompt in a pseudo-terminal (util-linux `script`), and Ctrl-C without a terminal.

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>

#include "cli_test_support.hpp"
#include "ehatune/client/client.hpp"
#include "server_test_support.hpp"

#ifndef EHATUNE_BINARY
#error "EHATUNE_BINARY must name the ehatune executable"
#endif

extern char** environ;

namespace ehatune::test {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

std::size_t count(const std::string& text, const std::string& part) {
  std::size_t n = 0;
  for (auto at = text.find(part); at != std::string::npos; at = text.find(part, at + 1)) ++n;
  return n;
}

/// A running service and a scratch directory; runs the binary through the shell.
class CliRemote : public CliFixture {
 public:
  [[nodiscard]] std::string binary() const { return quote(EHATUNE_BINARY); }
  [[nodiscard]] std::string url_flag() const { return " --url " + server_.base_url(); }

  /// `ehatune ARGS` with stdout and stderr to files (pipes, not terminals), stdin /dev/null.
  RunResult run(const std::string& args, const std::string& env = "") const {
    const fs::path out = dir_ / "stdout.txt";
    const fs::path err = dir_ / "stderr.txt";
    const std::string command = env + " " + binary() + " " + args + " >" + quote(out.string()) +
                                " 2>" + quote(err.string()) + " </dev/null";
    return run_shell(command, out, err);
  }

  [[nodiscard]] client::Client client() const { return client::Client(server_.base_url()); }

  std::string submit_long() const {
    const auto job = client().submit(small_spec(4, 2000, 0.1));
    EXPECT_TRUE(job) << job.error().describe();
    return job ? job->id : std::string();
  }

  TestServer server_;
};

const char* kSmall =
    R"({"simulation": {"duration": 0.05}, "tuner": {"particles": 4, "iterations": 5}})";

// =============================================================================================
// In a pipe

TEST_F(CliRemote, SubmitWaitPrintsPlainLinesAndTheJob) {
  const std::string spec = write("small.json", kSmall);
  const RunResult r = run("submit " + quote(spec) + " --wait" + url_flag());
  ASSERT_EQ(r.exit_code, kOk) << r.err;
  const json job = stdout_json(r);
  EXPECT_EQ(job["status"], "succeeded");
  const std::string id = job["id"].get<std::string>();
  // stderr: one plain line per iteration (no \r), then the final line.
  EXPECT_EQ(r.err.find('\r'), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("submitted " + id), std::string::npos) << r.err;
  for (int i = 1; i <= 5; ++i) {
    EXPECT_NE(r.err.find(id + " iteration " + std::to_string(i) + "/5  gbest "), std::string::npos)
        << r.err;
  }
  EXPECT_NE(r.err.find(id + " succeeded: 5/5 iterations, 20 evaluations, gbest "),
            std::string::npos)
      << r.err;

  // --quiet: nothing on stderr.
  const RunResult quiet = run("submit " + quote(spec) + " --wait --quiet" + url_flag());
  EXPECT_EQ(quiet.exit_code, kOk);
  EXPECT_EQ(quiet.err, "");
  EXPECT_EQ(stdout_json(quiet)["status"], "succeeded");
}

TEST_F(CliRemote, EveryCommandInAPipeWithItsExitCode) {
  const std::string spec = write("small.json", kSmall);
  const RunResult submitted = run("submit " + quote(spec) + url_flag());
  ASSERT_EQ(submitted.exit_code, kOk) << submitted.err;
  const std::string id = stdout_json(submitted)["id"].get<std::string>();
  EXPECT_EQ(submitted.err, "");

  const RunResult waited = run("wait " + id + " --quiet" + url_flag());
  ASSERT_EQ(waited.exit_code, kOk) << waited.err;
  EXPECT_EQ(stdout_json(waited)["status"], "succeeded");

  const RunResult status = run("status " + id + url_flag());
  EXPECT_EQ(status.exit_code, kOk) << status.err;
  const json job = stdout_json(status);
  EXPECT_EQ(job["status"], "succeeded");
  EXPECT_TRUE(job.contains("spec"));

  const RunResult table = run("status " + id + " --output table" + url_flag());
  EXPECT_EQ(table.exit_code, kOk);
  EXPECT_NE(table.out.find("status      succeeded (stop: iterations)"), std::string::npos)
      << table.out;
  EXPECT_NE(table.out.find("best gains  kp "), std::string::npos) << table.out;

  const RunResult history = run("history " + id + " --since 3" + url_flag());
  EXPECT_EQ(history.exit_code, kOk) << history.err;
  const json h = stdout_json(history);
  ASSERT_EQ(h["history"].size(), 2U);
  EXPECT_EQ(h["history"][0]["iteration"], 4);
  const RunResult history_table = run("history " + id + " --output table" + url_flag());
  EXPECT_EQ(count(history_table.out, "\n"), 7U) << history_table.out;  // header, 5, footer

  const RunResult result = run("result " + id + url_flag());
  EXPECT_EQ(result.exit_code, kOk) << result.err;
  const json res = stdout_json(result);
  EXPECT_EQ(res["evaluations"], 20);
  EXPECT_TRUE(res["gains"]["kp"].is_number());
  const RunResult result_table = run("result " + id + " --output table" + url_flag());
  EXPECT_NE(result_table.out.find("rmse        "), std::string::npos) << result_table.out;
  EXPECT_NE(result_table.out.find("gains       smc_pid  kp "), std::string::npos);

  const RunResult list = run("list --status succeeded" + url_flag());
  EXPECT_EQ(list.exit_code, kOk) << list.err;
  EXPECT_EQ(stdout_json(list)["jobs"][0]["id"], id);
  const RunResult list_table = run("list --output table" + url_flag());
  EXPECT_NE(list_table.out.find(id), std::string::npos);
  EXPECT_NE(list_table.out.find("succeeded  5/5"), std::string::npos) << list_table.out;

  // Cancelling a finished job: 409, exit 1.
  const RunResult late = run("cancel " + id + url_flag());
  EXPECT_EQ(late.exit_code, kJobFailed);
  EXPECT_NE(late.err.find("job_finished"), std::string::npos) << late.err;
  EXPECT_EQ(late.out, "");

  // A result that is not there yet: 409, exit 1. Cancelling it: exit 0, then status exit 1.
  const std::string running = submit_long();
  const RunResult early = run("result " + running + url_flag());
  EXPECT_EQ(early.exit_code, kJobFailed);
  EXPECT_NE(early.err.find("job_not_finished"), std::string::npos) << early.err;
  const RunResult cancel = run("cancel " + running + url_flag());
  EXPECT_EQ(cancel.exit_code, kOk) << cancel.err;
  const RunResult ended = run("wait " + running + url_flag());
  EXPECT_EQ(ended.exit_code, kJobFailed) << ended.err;
  EXPECT_EQ(stdout_json(ended)["status"], "cancelled");
  EXPECT_NE(ended.err.find(running + " cancelled: "), std::string::npos) << ended.err;
  EXPECT_EQ(run("status " + running + url_flag()).exit_code, kJobFailed);
}

TEST_F(CliRemote, TheResultTableShowsConstraintsScenariosPolishAndPhases) {
  // A robust job with a constraint it cannot meet, and a polished one: the table has the
  // constraint with its violation, feasible NO and the warning, a row per scenario, the polish
  // summary, and the history its PHASE column.
  const std::string robust = write("robust.json", R"({"simulation": {"duration": 0.02},
      "scenarios": [{"M": 40}, {"M": 80, "beta": 5e8}], "objective": {"aggregate": "worst"},
      "tuner": {"particles": 3, "iterations": 2, "constraints": {"rmse": {"max": 1e-12}}}})");
  const RunResult submitted = run("submit " + quote(robust) + " --wait --quiet" + url_flag());
  ASSERT_EQ(submitted.exit_code, kOk) << submitted.err;
  const std::string id = stdout_json(submitted)["id"].get<std::string>();
  const RunResult table = run("result " + id + " --output table" + url_flag());
  EXPECT_NE(table.out.find("feasible    NO"), std::string::npos) << table.out;
  EXPECT_NE(table.out.find("constraint  rmse <= 1e-12: "), std::string::npos) << table.out;
  EXPECT_NE(table.out.find("VIOLATED by "), std::string::npos) << table.out;
  EXPECT_NE(table.out.find("warning     no feasible gains found"), std::string::npos) << table.out;
  EXPECT_NE(table.out.find("recheck     cost at step/10"), std::string::npos) << table.out;
  EXPECT_NE(table.out.find("aggregate   worst of 2 scenarios: cost "), std::string::npos)
      << table.out;
  EXPECT_NE(table.out.find("{\"M\":40.0}"), std::string::npos) << table.out;
  EXPECT_NE(table.out.find("{\"M\":80.0,\"beta\":500000000.0}"), std::string::npos) << table.out;

  const std::string polished = write("polish.json", R"({"simulation": {"duration": 0.02},
      "tuner": {"particles": 3, "iterations": 2,
                "polish": {"method": "nelder_mead", "evaluations": 12}}})");
  const RunResult done = run("submit " + quote(polished) + " --wait --quiet" + url_flag());
  ASSERT_EQ(done.exit_code, kOk) << done.err;
  const std::string pid = stdout_json(done)["id"].get<std::string>();
  const RunResult ptable = run("result " + pid + " --output table" + url_flag());
  EXPECT_NE(ptable.out.find("polish      nelder_mead: cost "), std::string::npos) << ptable.out;
  EXPECT_EQ(ptable.out.find("feasible"), std::string::npos) << ptable.out;  // no constraints
  const RunResult history = run("history " + pid + " --output table" + url_flag());
  EXPECT_NE(history.out.find("PHASE"), std::string::npos) << history.out;
  EXPECT_NE(history.out.find("polish initial"), std::string::npos) << history.out;
}

TEST_F(CliRemote, BadInputExitsTwo) {
  const RunResult bad =
      run("submit " + quote(write("bad.json", R"({"tuner": {"particles": 0}})")) + url_flag());
  EXPECT_EQ(bad.exit_code, kBadUsage);
  EXPECT_NE(bad.err.find("bad spec: /tuner/particles"), std::string::npos) << bad.err;
  EXPECT_EQ(bad.out, "");
  const RunResult broken =
      run("submit " + quote(write("broken.json", R"({"tuner": )")) + url_flag());
  EXPECT_EQ(broken.exit_code, kBadUsage);
  EXPECT_NE(broken.err.find("malformed JSON"), std::string::npos) << broken.err;
  const RunResult unknown = run("status job-999" + url_flag());
  EXPECT_EQ(unknown.exit_code, kBadUsage);
  EXPECT_NE(unknown.err.find("job_not_found"), std::string::npos) << unknown.err;
  EXPECT_EQ(run("status" + url_flag()).exit_code, kBadUsage);
  EXPECT_EQ(run("list --status sleeping" + url_flag()).exit_code, kBadUsage);
  EXPECT_EQ(run("list --output yaml" + url_flag()).exit_code, kBadUsage);
  EXPECT_EQ(run("status job-1 --url localhost:8080").exit_code, kBadUsage);
  EXPECT_EQ(run("status job-1 --timeout soon" + url_flag()).exit_code, kBadUsage);
  EXPECT_EQ(run("paper --threads 2" + url_flag()).exit_code, kBadUsage);
}

TEST_F(CliRemote, AnUnreachableServerExitsThreeQuickly) {
  // A port nothing listens on: bound, then closed.
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ASSERT_EQ(::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr), 0);
  socklen_t len = sizeof addr;
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len);
  ::close(fd);
  const std::string down =
      " --timeout 3 --url http://127.0.0.1:" + std::to_string(ntohs(addr.sin_port));
  const std::string spec = write("small.json", kSmall);
  for (const std::string& args : {"status job-1" + down, "submit " + quote(spec) + " --wait" + down,
                                  "list" + down, "simulate " + quote(spec) + down}) {
    const RunResult r = run(args);
    EXPECT_EQ(r.exit_code, kUnreachable) << args << "\n" << r.err;
    EXPECT_NE(r.err.find("could not connect"), std::string::npos) << r.err;
    EXPECT_LT(r.seconds, 3.0 + 1.0) << args;
  }
}

TEST_F(CliRemote, UrlFromTheEnvironmentAndSimulateOnTheServiceOrHere) {
  const std::string spec =
      write("sim.json", R"({"simulation": {"duration": 0.05, "trace_points": 20}})");
  const RunResult local = run("simulate " + quote(spec));
  ASSERT_EQ(local.exit_code, kOk) << local.err;
  const std::string env = "EHATUNE_URL=" + server_.base_url();
  const RunResult remote = run("simulate " + quote(spec), env);
  ASSERT_EQ(remote.exit_code, kOk) << remote.err;
  EXPECT_EQ(remote.out, local.out);  // the same engine, the same JSON, byte for byte
  const RunResult flag = run("simulate " + quote(spec) + url_flag());
  EXPECT_EQ(flag.out, local.out);
  // --local runs here even with EHATUNE_URL pointing at a dead port.
  const RunResult forced =
      run("simulate " + quote(spec) + " --local", "EHATUNE_URL=http://127.0.0.1:1");
  EXPECT_EQ(forced.exit_code, kOk) << forced.err;
  EXPECT_EQ(forced.out, local.out);
  const RunResult dead =
      run("simulate " + quote(spec) + " --timeout 2", "EHATUNE_URL=http://127.0.0.1:1");
  EXPECT_EQ(dead.exit_code, kUnreachable);
  // A failing simulation exits 1 either way.
  const std::string absurd = write("absurd.json",
                                   R"({"simulation": {"duration": 0.05}, "plant": {"u_max": 1e6},
          "controller": {"type": "pid", "gains": {"kp": 1e7, "ki": 0, "kd": 0}}})");
  EXPECT_EQ(run("simulate " + quote(absurd)).exit_code, kJobFailed);
  EXPECT_EQ(run("simulate " + quote(absurd) + url_flag()).exit_code, kJobFailed);
  // Other service commands take EHATUNE_URL too.
  const RunResult list = run("list", env);
  EXPECT_EQ(list.exit_code, kOk) << list.err;
  EXPECT_TRUE(stdout_json(list).contains("jobs"));
}

TEST(CliRemoteAuth, TokenFromTheFlagOrTheEnvironment) {
  server::ServerConfig config = test_config();
  config.auth_tokens = {"lab-token"};
  TestServer server(config);
  const fs::path dir = fs::temp_directory_path();
  const fs::path out = dir / ("ehatune_cli_auth_" + std::to_string(::getpid()) + ".out");
  const fs::path err = dir / ("ehatune_cli_auth_" + std::to_string(::getpid()) + ".err");
  const auto run = [&](const std::string& env, const std::string& args) {
    return run_shell(env + " " + quote(EHATUNE_BINARY) + " list --url " + server.base_url() + " " +
                         args + " >" + quote(out.string()) + " 2>" + quote(err.string()) +
                         " </dev/null",
                     out, err);
  };
  const RunResult none = run("", "");
  EXPECT_EQ(none.exit_code, kBadUsage);
  EXPECT_NE(none.err.find("HTTP 401"), std::string::npos) << none.err;
  EXPECT_EQ(run("", "--token lab-token").exit_code, kOk);
  EXPECT_EQ(run("EHATUNE_TOKEN=lab-token", "").exit_code, kOk);
  EXPECT_EQ(run("EHATUNE_TOKEN=guess", "").exit_code, kBadUsage);
  fs::remove(out);
  fs::remove(err);
}

TEST_F(CliRemote, AJobCancelledByAnotherClientExitsOne) {
  const std::string spec = write("long.json", small_spec(4, 2000, 0.1).dump());
  std::thread canceller([this] {
    const client::Client c = client();
    // Cancel the job once it runs (bounded: 20 s).
    for (int i = 0; i < 400; ++i) {
      const auto page = c.list();
      if (page && !page->jobs.empty() && page->jobs.front().status == client::JobState::running) {
        (void)c.cancel(page->jobs.front().id);
        return;
      }
      std::this_thread::sleep_for(50ms);
    }
  });
  const RunResult r = run("submit " + quote(spec) + " --wait" + url_flag());
  canceller.join();
  EXPECT_EQ(r.exit_code, kJobFailed) << r.err;
  EXPECT_EQ(stdout_json(r)["status"], "cancelled");
  EXPECT_NE(r.err.find(" cancelled: "), std::string::npos) << r.err;
}

/// Starts `ehatune ARGS` with stdin from /dev/null and stdout/stderr to files; returns its pid.
pid_t spawn(const std::vector<std::string>& args, const fs::path& out, const fs::path& err) {
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 0, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&actions, 1, out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_addopen(&actions, 2, err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  std::vector<std::string> all{EHATUNE_BINARY};
  all.insert(all.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (std::string& a : all) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = -1;
  EXPECT_EQ(posix_spawn(&pid, EHATUNE_BINARY, &actions, nullptr, argv.data(), environ), 0);
  posix_spawn_file_actions_destroy(&actions);
  return pid;
}

/// waitpid with a deadline: the exit code, or -1 (killed after the deadline).
int wait_exit(pid_t pid, std::chrono::milliseconds timeout) {
  const auto deadline = Clock::now() + timeout;
  int status = 0;
  while (Clock::now() < deadline) {
    if (::waitpid(pid, &status, WNOHANG) == pid)
      return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    std::this_thread::sleep_for(10ms);
  }
  ::kill(pid, SIGKILL);
  ::waitpid(pid, &status, 0);
  return -1;
}

TEST_F(CliRemote, CtrlCWithoutATerminalDetaches) {
  const std::string id = submit_long();
  const fs::path out = dir_ / "out.txt";
  const fs::path err = dir_ / "err.txt";
  const pid_t pid = spawn({"wait", id, "--url", server_.base_url()}, out, err);
  ASSERT_GT(pid, 0);
  // Once it follows the job (bounded: 20 s), Ctrl-C.
  for (int i = 0; i < 400 && read_file(err).find("iteration") == std::string::npos; ++i) {
    std::this_thread::sleep_for(50ms);
  }
  ASSERT_NE(read_file(err).find("iteration"), std::string::npos) << read_file(err);
  ::kill(pid, SIGINT);
  EXPECT_EQ(wait_exit(pid, 10s), kDetached);
  const std::string e = read_file(err);
  EXPECT_EQ(e.find("Cancel job"), std::string::npos) << e;  // nobody to ask
  EXPECT_NE(e.find("detached from " + id + " (it goes on); follow it again with: ehatune wait " +
                   id + " --url " + server_.base_url()),
            std::string::npos)
      << e;
  EXPECT_EQ(read_file(out), "");
  const auto job = client().get(id);
  ASSERT_TRUE(job);
  EXPECT_FALSE(job->finished());
  EXPECT_TRUE(client().cancel(id));
}

// =============================================================================================
// In a pseudo-terminal

bool have_script() {
  return std::system("command -v script >/dev/null 2>&1") == 0;
}

/// `script` running `inner` on a fresh pseudo-terminal. script starts `$SHELL -c inner`; dash (the
/// /bin/sh of Debian) forks for it and, as a non-interactive shell, dies of the terminal's SIGINT
/// itself, so script would report 130 whatever ehatune returned. `exec` puts ehatune in the
/// shell's place, so what script reports is ehatune's own exit code, with any $SHELL.
std::string in_a_terminal(const std::string& inner) {
  return "script -qec " + quote("exec " + inner) + " /dev/null";
}

TEST_F(CliRemote, ProgressBarRedrawsOneLineOnATerminal) {
  ASSERT_TRUE(have_script()) << "script(1) is missing: deploy/test.sh installs it (bsdutils)";
  const std::string spec = write("eight.json", small_spec(4, 8, 0.05).dump());
  const fs::path out = dir_ / "tty.txt";
  const std::string inner = binary() + " submit " + quote(spec) + " --wait" + url_flag();
  const RunResult r =
      run_shell(in_a_terminal(inner) + " </dev/null >" + quote(out.string()), out, "");
  ASSERT_EQ(r.exit_code, kOk) << r.out;
  // The bar: drawn at 0, then redrawn in place with \r (the first and the last iteration always).
  EXPECT_GE(count(r.out, "\r[....................] 0/8  job-"), 1U) << r.out;
  EXPECT_GE(count(r.out, "\r["), 3U) << r.out;
  EXPECT_NE(r.out.find("\r[####################] 8/8  gbest "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("ETA "), std::string::npos);
  // Plain per-iteration lines are not printed on a terminal; the final line is.
  EXPECT_EQ(r.out.find(" iteration 1/8"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find(" succeeded: 8/8 iterations, 32 evaluations, gbest "), std::string::npos)
      << r.out;
  // stdout is a terminal too: the job as a table.
  EXPECT_NE(r.out.find("status      succeeded (stop: iterations)"), std::string::npos) << r.out;
}

/// The keyboard: waits (at most 20 s) for the bar, sends ^C, waits for the prompt, answers.
std::string write_feeder(const fs::path& dir, const fs::path& out, const std::string& answer) {
  const fs::path path = dir / "feeder.sh";
  std::ofstream(path) << "i=0\n"
                      << "while [ $i -lt 400 ] && ! grep -q ' running' " << quote(out.string())
                      << " 2>/dev/null; do sleep 0.05; i=$((i+1)); done\n"
                      << "sleep 0.3\nprintf '\\003'\n"
                      << "i=0\n"
                      << "while [ $i -lt 400 ] && ! grep -q 'Cancel job' " << quote(out.string())
                      << "; do sleep 0.05; i=$((i+1)); done\n"
                      << "printf '" << answer << "\\n'\n";
  return path.string();
}

/// Runs `ehatune wait ID` in a pseudo-terminal, presses Ctrl-C once the bar is drawn and then
/// answers `answer` to the prompt. Every step is bounded.
RunResult ctrl_c_in_a_terminal(const fs::path& dir, const std::string& id, const std::string& url,
                               const std::string& answer) {
  const fs::path out = dir / "tty.txt";
  const std::string inner = quote(EHATUNE_BINARY) + " wait " + id + " --url " + url;
  const std::string feeder = write_feeder(dir, out, answer);
  return run_shell(
      "sh " + quote(feeder) + " | " + in_a_terminal(inner) + " >" + quote(out.string()), out, "");
}

TEST_F(CliRemote, CtrlCOnATerminalAsksAndYesCancels) {
  ASSERT_TRUE(have_script()) << "script(1) is missing: deploy/test.sh installs it (bsdutils)";
  const std::string id = submit_long();
  const RunResult r = ctrl_c_in_a_terminal(dir_, id, server_.base_url(), "y");
  EXPECT_EQ(r.exit_code, kJobFailed) << r.out;
  EXPECT_NE(r.out.find("Cancel job " + id + " on the server? [y/N] "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("cancelling " + id), std::string::npos) << r.out;
  EXPECT_NE(r.out.find(id + " cancelled: "), std::string::npos) << r.out;
  const auto job = client().get(id);
  ASSERT_TRUE(job);
  EXPECT_EQ(job->status, client::JobState::cancelled);
  EXPECT_LT(r.seconds, 30.0);
}

TEST_F(CliRemote, CtrlCOnATerminalAsksAndNoDetaches) {
  ASSERT_TRUE(have_script()) << "script(1) is missing: deploy/test.sh installs it (bsdutils)";
  const std::string id = submit_long();
  const RunResult r = ctrl_c_in_a_terminal(dir_, id, server_.base_url(), "n");
  EXPECT_EQ(r.exit_code, kDetached) << r.out;
  EXPECT_NE(r.out.find("Cancel job " + id + " on the server? [y/N] "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("detached from " + id + " (it goes on)"), std::string::npos) << r.out;
  const auto job = client().get(id);
  ASSERT_TRUE(job);
  EXPECT_FALSE(job->finished());
  EXPECT_TRUE(client().cancel(id));
  EXPECT_LT(r.seconds, 30.0);
}

}  // namespace
}  // namespace ehatune::test
