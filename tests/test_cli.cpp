// The `ehatune` executable end to end: runs the real binary (EHATUNE_BINARY) on temporary spec
// files and checks its JSON output, its stderr and its exit codes (cli/command_line.hpp).
// `ehatune paper` is not run here (too slow); the paper experiment has its own test.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "cli_test_support.hpp"
#include "ehatune/core/job.hpp"
#include "ehatune/wire/job_spec_json.hpp"
#include "result_test_support.hpp"

#ifndef EHATUNE_BINARY
#error "EHATUNE_BINARY must name the ehatune executable"
#endif

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

using namespace ehatune::test;

/// Runs the binary on files in a scratch directory.
class CliTest : public CliFixture {
 protected:
  /// Runs `ehatune ARGS` through the shell (ARGS are already quoted where needed), optionally
  /// with standard input from `stdin_path`.
  RunResult run(const std::string& args, const std::string& stdin_path = "") const {
    const fs::path out = dir_ / "stdout.txt";
    const fs::path err = dir_ / "stderr.txt";
    std::string command = quote(EHATUNE_BINARY) + " " + args + " >" + quote(out.string()) + " 2>" +
                          quote(err.string());
    if (!stdin_path.empty()) command += " <" + quote(stdin_path);
    return run_shell(command, out, err);
  }
};

// ---------------------------------------------------------------------------------------------
// spec

TEST_F(CliTest, SpecPrintsTheNormalisedPaperJob) {
  const json expected = ehatune::wire::to_json(ehatune::JobSpec{});
  const RunResult none = run("spec");
  EXPECT_EQ(none.exit_code, kOk) << none.err;
  EXPECT_EQ(stdout_json(none), expected);
  EXPECT_EQ(none.err, "");

  const std::string empty = write("empty.json", "{}");
  const RunResult file = run("spec " + quote(empty));
  EXPECT_EQ(file.exit_code, kOk) << file.err;
  EXPECT_EQ(stdout_json(file), expected);

  const RunResult piped = run("spec -", empty);
  EXPECT_EQ(piped.exit_code, kOk) << piped.err;
  EXPECT_EQ(stdout_json(piped), expected);
}

TEST_F(CliTest, SpecFillsDefaultsAroundAPartialSpec) {
  const std::string text =
      R"({"controller": {"type": "pid", "gains": {"kp": 1000, "ti": 0.02, "td": 0.004}},
          "tuner": {"particles": 4}})";
  const RunResult r = run("spec " + quote(write("partial.json", text)));
  ASSERT_EQ(r.exit_code, kOk) << r.err;
  const json out = stdout_json(r);
  EXPECT_EQ(out, ehatune::wire::to_json(ehatune::wire::parse_job_spec_text(text)));
  EXPECT_EQ(out["controller"]["gains"]["ki"].get<double>(), 1000.0 / 0.02);
  EXPECT_EQ(out["tuner"]["particles"], 4);
  EXPECT_EQ(out["tuner"]["iterations"], 100);
  // The output is itself a spec that normalises to itself.
  const RunResult again = run("spec " + quote(write("again.json", r.out)));
  EXPECT_EQ(again.exit_code, kOk) << again.err;
  EXPECT_EQ(stdout_json(again), out);
}

// ---------------------------------------------------------------------------------------------
// simulate

TEST_F(CliTest, SimulateSmallSpec) {
  const RunResult r =
      run("simulate " +
          quote(write("small.json", R"({"simulation": {"duration": 0.05, "trace_points": 20}})")));
  ASSERT_EQ(r.exit_code, kOk) << r.err;
  const json out = stdout_json(r);
  EXPECT_EQ(out["status"], "ok");
  EXPECT_EQ(out["message"], "");
  EXPECT_DOUBLE_EQ(out["time_reached"].get<double>(), 0.05);
  EXPECT_EQ(out["plant_steps"], 5000);
  EXPECT_EQ(out["gains"]["controller"], "smc_pid");
  EXPECT_EQ(out["metrics"]["samples"], 50);
  const double cost = out["cost"].get<double>();
  EXPECT_TRUE(std::isfinite(cost));
  EXPECT_GT(cost, 0.0);
  EXPECT_EQ(cost, out["metrics"]["rmse"].get<double>());
  EXPECT_TRUE(out["metrics"]["overshoot"].is_number());  // step reference
  EXPECT_GT(out["trace"]["t"].size(), 0U);
  EXPECT_LE(out["trace"]["t"].size(), 20U);
  EXPECT_EQ(out["trace"]["t"].size(), out["trace"]["x_p"].size());
}

TEST_F(CliTest, SimulateWithAbsurdGainsFailsWithAFiniteCost) {
  // With the rig's 10 V saturation a PID with kp = 1e7 is only a relay around the target (the run
  // is ok); with a 1e6 V "saturation" it throws the piston into the end stop.
  const RunResult relay = run("simulate " + quote(write("relay.json", R"({
      "simulation": {"duration": 0.05},
      "controller": {"type": "pid", "gains": {"kp": 1e7, "ki": 0, "kd": 0}}})")));
  EXPECT_EQ(relay.exit_code, kOk) << relay.err;
  EXPECT_EQ(stdout_json(relay)["status"], "ok");

  for (const char* text :
       {R"({"plant": {"u_max": 1e6}, "simulation": {"duration": 0.05},
                               "controller": {"type": "pid", "gains": {"kp": 1e7, "ki": 0, "kd": 0}}})",
        R"({"controller": {"type": "pid", "gains": {"kp": -1e7, "ki": 0, "kd": 0}}})"}) {
    SCOPED_TRACE(text);
    const RunResult r = run("simulate " + quote(write("absurd.json", text)));
    EXPECT_EQ(r.exit_code, kJobFailed) << r.err;
    const json out = stdout_json(r);
    const std::string status = out["status"].get<std::string>();
    EXPECT_TRUE(status == "diverged" || status == "stroke_limit") << status;
    EXPECT_NE(out["message"].get<std::string>(), "");
    ASSERT_TRUE(out["cost"].is_number());
    const double cost = out["cost"].get<double>();
    EXPECT_TRUE(std::isfinite(cost));
    EXPECT_GE(cost, ehatune::kFailurePenalty);  // ranks below every successful run
    EXPECT_GT(out["time_reached"].get<double>(), 0.0);
    EXPECT_LT(out["time_reached"].get<double>(), 0.5);
  }
}

// ---------------------------------------------------------------------------------------------
// errors and usage

TEST_F(CliTest, BadSpecExitsTwoWithThePathOnStderr) {
  const std::string inverted =
      write("inverted.json", R"({"tuner": {"bounds": {"kp": [3000, 1]}}})");
  for (const char* command : {"spec", "simulate", "tune"}) {
    SCOPED_TRACE(command);
    const RunResult r = run(std::string(command) + " " + quote(inverted));
    EXPECT_EQ(r.exit_code, kBadUsage);
    EXPECT_NE(r.err.find("/tuner/bounds/kp/1"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("bad spec"), std::string::npos) << r.err;
    EXPECT_EQ(r.out, "");
  }
  // A number beyond double range is a bad spec with its path (it used to abort the program).
  const RunResult huge = run("simulate " + quote(write("huge.json", R"({"plant": {"M": 1e400}})")));
  EXPECT_EQ(huge.exit_code, kBadUsage);
  EXPECT_NE(huge.err.find("/plant/M"), std::string::npos) << huge.err;
  // Malformed JSON.
  const RunResult broken = run("simulate " + quote(write("broken.json", R"({"plant": )")));
  EXPECT_EQ(broken.exit_code, kBadUsage);
  EXPECT_NE(broken.err.find("malformed JSON"), std::string::npos) << broken.err;
  // A file that does not exist.
  const RunResult missing = run("simulate " + quote((dir_ / "nope.json").string()));
  EXPECT_EQ(missing.exit_code, kBadUsage);
  EXPECT_NE(missing.err.find("nope.json"), std::string::npos) << missing.err;
}

TEST_F(CliTest, UsageErrorsExitTwo) {
  const RunResult unknown = run("frobnicate");
  EXPECT_EQ(unknown.exit_code, kBadUsage);
  EXPECT_NE(unknown.err.find("unknown command \"frobnicate\""), std::string::npos) << unknown.err;
  EXPECT_NE(unknown.err.find("usage:"), std::string::npos);
  EXPECT_EQ(unknown.out, "");

  const RunResult nothing = run("");
  EXPECT_EQ(nothing.exit_code, kBadUsage);
  EXPECT_NE(nothing.err.find("usage:"), std::string::npos);

  const RunResult help = run("--help");
  EXPECT_EQ(help.exit_code, kOk);
  EXPECT_NE(help.out.find("usage:"), std::string::npos);

  const std::string spec = write("spec.json", "{}");
  EXPECT_EQ(run("simulate").exit_code, kBadUsage);
  EXPECT_EQ(run("simulate " + quote(spec) + " " + quote(spec)).exit_code, kBadUsage);
  EXPECT_EQ(run("simulate " + quote(spec) + " --fast").exit_code, kBadUsage);
  const RunResult threads = run("tune " + quote(spec) + " --threads many");
  EXPECT_EQ(threads.exit_code, kBadUsage);
  EXPECT_NE(threads.err.find("--threads"), std::string::npos) << threads.err;
  EXPECT_EQ(run("tune " + quote(spec) + " --threads").exit_code, kBadUsage);
}

// ---------------------------------------------------------------------------------------------
// help, version, suggestions, completion (CLI11)

TEST_F(CliTest, VersionIsTheProjectVersion) {
  const RunResult r = run("--version");
  EXPECT_EQ(r.exit_code, kOk) << r.err;
  EXPECT_TRUE(r.out.starts_with(std::string("ehatune ") + EHATUNE_PROJECT_VERSION)) << r.out;
  EXPECT_EQ(r.out.find('\n'), r.out.size() - 1) << r.out;  // one line
  EXPECT_EQ(r.err, "");
}

TEST_F(CliTest, EveryCommandHasHelpWithItsOptionsAndAnExample) {
  const RunResult top = run("--help");
  ASSERT_EQ(top.exit_code, kOk) << top.err;
  EXPECT_EQ(run("help").out, top.out);
  const std::vector<std::string> commands{"paper",   "simulate", "tune",   "spec",
                                          "serve",   "submit",   "wait",   "status",
                                          "history", "result",   "cancel", "list"};
  for (const std::string& c : commands) {
    SCOPED_TRACE(c);
    EXPECT_NE(top.out.find("\n  " + c + " "), std::string::npos) << top.out;
    const RunResult flag = run(c + " --help");
    EXPECT_EQ(flag.exit_code, kOk) << flag.err;
    EXPECT_NE(flag.out.find("usage: ehatune " + c), std::string::npos) << flag.out;
    EXPECT_NE(flag.out.find("Example:\n  ehatune " + c), std::string::npos) << flag.out;
    EXPECT_NE(flag.out.find("-h,--help"), std::string::npos) << flag.out;
    const RunResult topic = run("help " + c);
    EXPECT_EQ(topic.exit_code, kOk) << topic.err;
    EXPECT_EQ(topic.out, flag.out);
  }
  const RunResult tune = run("tune --help");
  EXPECT_NE(tune.out.find("--threads N"), std::string::npos) << tune.out;
  EXPECT_NE(tune.out.find("--quiet"), std::string::npos) << tune.out;
  const RunResult result = run("result --help");
  for (const char* o :
       {"--url URL", "--token T", "--timeout S", "--cacert FILE", "--output json|table|csv"}) {
    EXPECT_NE(result.out.find(o), std::string::npos) << o << "\n" << result.out;
  }
  // serve's flags are the server's settings (server::setting_names()), with their variables.
  const RunResult serve = run("serve --help");
  for (const char* o : {"--port PORT", "[EHATUNE_PORT]", "--config FILE", "--print-config"}) {
    EXPECT_NE(serve.out.find(o), std::string::npos) << o << "\n" << serve.out;
  }
  const RunResult unknown = run("help frobnicate");
  EXPECT_EQ(unknown.exit_code, kBadUsage);
  EXPECT_NE(unknown.err.find("unknown command \"frobnicate\""), std::string::npos);
}

TEST_F(CliTest, MisspellingsGetASuggestionAndMissingArgumentsTheUsage) {
  const RunResult command = run("tnue spec.json");
  EXPECT_EQ(command.exit_code, kBadUsage);
  EXPECT_NE(command.err.find("did you mean `ehatune tune`?"), std::string::npos) << command.err;
  EXPECT_EQ(command.out, "");

  const std::string spec = write("spec.json", "{}");
  const RunResult option = run("tune " + quote(spec) + " --thread 2");
  EXPECT_EQ(option.exit_code, kBadUsage);
  EXPECT_NE(option.err.find("did you mean --threads?"), std::string::npos) << option.err;
  EXPECT_NE(option.err.find("usage: ehatune tune"), std::string::npos) << option.err;

  const RunResult missing = run("tune");
  EXPECT_EQ(missing.exit_code, kBadUsage);
  EXPECT_NE(missing.err.find("SPEC.json is required"), std::string::npos) << missing.err;
  EXPECT_NE(missing.err.find("usage: ehatune tune [options] SPEC.json"), std::string::npos)
      << missing.err;
  EXPECT_NE(missing.err.find("ehatune tune --help"), std::string::npos) << missing.err;

  const RunResult value = run("history job-1 --since");
  EXPECT_EQ(value.exit_code, kBadUsage);
  EXPECT_NE(value.err.find("usage: ehatune history"), std::string::npos) << value.err;

  const RunResult choice = run("result job-1 --output yaml");
  EXPECT_EQ(choice.exit_code, kBadUsage);
  EXPECT_NE(choice.err.find("yaml"), std::string::npos) << choice.err;
}

TEST_F(CliTest, CompletionScriptsOfferEveryCommandAndOption) {
  const fs::path bash = dir_ / "ehatune.bash";
  const RunResult b = run("completion bash --file " + quote(bash.string()));
  ASSERT_EQ(b.exit_code, kOk) << b.err;
  const std::string script = read_file(bash);
  EXPECT_EQ(script, run("completion bash").out);
  EXPECT_NE(script.find("complete -o filenames -F _ehatune ehatune"), std::string::npos);
  for (const char* word : {"paper", "simulate", "tune", "spec", "serve", "submit", "wait", "status",
                           "history", "result", "cancel", "list", "--threads", "--wait-timeout",
                           "--cacert", "--print-config", "--version"}) {
    EXPECT_NE(script.find(word), std::string::npos) << word;
  }
  // It is valid bash, and completes a command and an option's choices.
  const std::string complete =
      "source " + quote(bash.string()) +
      "; COMP_WORDS=(ehatune su); COMP_CWORD=1; _ehatune; echo \"${COMPREPLY[*]}\";"
      " COMP_WORDS=(ehatune result job-1 --output ''); COMP_CWORD=4; _ehatune;"
      " echo \"${COMPREPLY[*]}\"";
  const RunResult words = run_shell(
      "bash -c " + quote(complete) + " >" + quote((dir_ / "words.txt").string()) + " 2>&1",
      dir_ / "words.txt", "");
  EXPECT_EQ(words.exit_code, kOk) << words.out;
  EXPECT_EQ(words.out, "submit\njson table csv\n");

  const RunResult zsh = run("completion zsh");
  ASSERT_EQ(zsh.exit_code, kOk) << zsh.err;
  EXPECT_TRUE(zsh.out.starts_with("#compdef ehatune\n")) << zsh.out.substr(0, 100);
  EXPECT_NE(zsh.out.find("'--output[output (table on a terminal, else json; csv\\: trace or "
                         "history)]:json|table|csv:(json table csv)'"),
            std::string::npos)
      << zsh.out;
  EXPECT_EQ(run("completion fish").exit_code, kBadUsage);
}

TEST_F(CliTest, SimulateCsvIsTheTrace) {
  const std::string spec =
      write("short.json", R"({"simulation": {"duration": 0.02, "trace_points": 10}})");
  const RunResult j = run("simulate " + quote(spec));
  ASSERT_EQ(j.exit_code, kOk) << j.err;
  const json trace = stdout_json(j)["trace"];
  const RunResult csv = run("simulate " + quote(spec) + " --output csv");
  ASSERT_EQ(csv.exit_code, kOk) << csv.err;
  ASSERT_TRUE(csv.out.starts_with("t,x_r,x_p,e,u\n")) << csv.out;
  EXPECT_EQ(static_cast<std::size_t>(std::count(csv.out.begin(), csv.out.end(), '\n')),
            trace["t"].size() + 1)
      << csv.out;
}

// ---------------------------------------------------------------------------------------------
// tune

TEST_F(CliTest, TuneSmallPsoIsDeterministicAcrossThreads) {
  const std::string text =
      R"({"simulation": {"duration": 0.05}, "tuner": {"particles": 4, "iterations": 3}})";
  const std::string spec = write("pso.json", text);

  const RunResult one = run("tune " + quote(spec) + " --threads 1");
  ASSERT_EQ(one.exit_code, kOk) << one.err;
  const json a = stdout_json(one);
  EXPECT_EQ(a["method"], "pso");
  EXPECT_EQ(a["stop_reason"], "iterations");
  EXPECT_EQ(a["status"], "ok");
  ASSERT_EQ(a["history"].size(), 3U);
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(a["history"][i]["iteration"], i + 1);
    EXPECT_EQ(a["history"][i]["evaluations"], 4 * (i + 1));
  }
  EXPECT_EQ(a["iterations"], 3);
  EXPECT_EQ(a["evaluations"], 12);
  EXPECT_EQ(a["gbest_cost"], a["history"][2]["gbest_cost"]);
  EXPECT_EQ(a["gains"]["kp"], a["history"][2]["gbest"]["kp"]);
  EXPECT_TRUE(a["elapsed_seconds"].is_number());
  EXPECT_EQ(a["spec"], ehatune::wire::to_json(ehatune::wire::parse_job_spec_text(text)));
  // gbest never gets worse.
  EXPECT_LE(a["history"][2]["gbest_cost"].get<double>(),
            a["history"][0]["gbest_cost"].get<double>());
  // Progress on stderr, one line per iteration.
  EXPECT_NE(one.err.find("iteration 1/3"), std::string::npos) << one.err;
  EXPECT_NE(one.err.find("iteration 3/3"), std::string::npos) << one.err;

  const RunResult two = run("tune " + quote(spec) + " --threads=2 --quiet");
  ASSERT_EQ(two.exit_code, kOk) << two.err;
  EXPECT_EQ(two.err, "");  // --quiet
  const json b = stdout_json(two);
  EXPECT_EQ(without_elapsed(a), without_elapsed(b));
  // Bit-identical numbers, not merely equal after rounding: the text is the same too.
  EXPECT_EQ(without_elapsed(a).dump(), without_elapsed(b).dump());
}

TEST_F(CliTest, TuneProgressCountsPolishStepsAfterTheSwarm) {
  // Polish entries continue the iteration numbers past the swarm's budget: the log says
  // "polish step k" (the first and every tenth), not "iteration 4/3", 5/3, ...
  // (0.1 s: long enough that the simplex's points differ in cost, so it does not converge at once.)
  const std::string spec = write("polish.json", R"({"simulation": {"duration": 0.1},
      "tuner": {"particles": 4, "iterations": 3,
                "polish": {"method": "nelder_mead", "evaluations": 40}}})");
  const RunResult r = run("tune " + quote(spec) + " --threads 1");
  ASSERT_EQ(r.exit_code, kOk) << r.err;
  const json result = stdout_json(r);
  const std::size_t polish_entries = result["history"].size() - 3;
  ASSERT_GE(polish_entries, 10U) << result["history"].dump();
  EXPECT_NE(r.err.find("iteration 3/3"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("iteration 4/3"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("tune polish step 1  gbest "), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("tune polish step 10  gbest "), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("polish step 2 "), std::string::npos) << r.err;
  // The summary counts both.
  const std::string summary = "tune succeeded: 3/3 iterations + " +
                              std::to_string(polish_entries) + " polish steps, " +
                              std::to_string(result["evaluations"].get<std::size_t>()) +
                              " evaluations";
  EXPECT_NE(r.err.find(summary), std::string::npos) << r.err;
}

TEST_F(CliTest, TuneZieglerNicholsReportsKuAndTu) {
  const RunResult r =
      run("tune " + quote(write("zn.json", R"({"tuner": {"method": "ziegler_nichols"}})")));
  ASSERT_EQ(r.exit_code, kOk) << r.err;
  const json out = stdout_json(r);
  EXPECT_EQ(out["method"], "ziegler_nichols");
  EXPECT_TRUE(out["history"].empty());
  const json& zn = out["ziegler_nichols"];
  ASSERT_TRUE(zn.is_object()) << out.dump(2).substr(0, 2000);
  ASSERT_TRUE(zn["found"].get<bool>()) << zn.dump();
  const double ku = zn["ku"].get<double>();
  const double tu = zn["tu"].get<double>();
  EXPECT_GT(ku, 0.0);
  EXPECT_GT(tu, 0.0);
  EXPECT_DOUBLE_EQ(zn["kp"].get<double>(), 0.6 * ku);
  EXPECT_DOUBLE_EQ(zn["ti"].get<double>(), tu / 2.0);
  EXPECT_DOUBLE_EQ(zn["td"].get<double>(), tu / 8.0);
  // The reported gains are the PID row, in parallel form, run on the spec's SMC.
  EXPECT_EQ(out["gains"]["kp"], zn["rows"]["pid"]["kp"]);
  EXPECT_EQ(out["gains"]["ki"], zn["rows"]["pid"]["ki"]);
  EXPECT_EQ(out["gains"]["kd"], zn["rows"]["pid"]["kd"]);
  EXPECT_EQ(out["gains"]["controller"], "smc_pid");
  EXPECT_GT(zn["simulations"].get<int>(), 0);
}

}  // namespace
