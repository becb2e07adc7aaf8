// `ehatune serve` for real: the effective configuration (flags > environment > config file >
// defaults, shown by --print-config), the example config of deploy/, the default data directory,
// bearer tokens from a file, and a database that cannot be used (corrupt, newer, in use, in a
// directory that does not exist) refused at startup with exit status 2 and a clear message,
// leaving the file untouched.

#include <gtest/gtest.h>

#include <sys/stat.h>

#include <filesystem>
#include <nlohmann/json.hpp>

#include "serve_process.hpp"
#include "server_test_support.hpp"
#include "store_test_support.hpp"

#ifndef EHATUNE_SOURCE_DIR
#error "EHATUNE_SOURCE_DIR must name the source tree"
#endif

namespace ehatune::test {
namespace {

using namespace std::chrono_literals;

struct Outcome {
  int status;
  std::string out;
  std::string err;
};

Outcome run_ehatune(const std::vector<std::string>& args,
                    const std::vector<std::string>& env = {}) {
  EhatuneProcess p(args, env);
  std::string out = p.read_all();
  const int status = p.wait();
  return Outcome{status, std::move(out), p.log()};
}

/// The `name = value  # source` line of a --print-config output.
std::string line_of(const std::string& config, const std::string& name) {
  std::istringstream lines(config);
  std::string line;
  while (std::getline(lines, line)) {
    if (line.rfind(name + " = ", 0) == 0 || line.rfind("# " + name + " = ", 0) == 0) return line;
  }
  return {};
}

TEST(ServeConfig, FlagsBeatTheEnvironmentWhichBeatsTheFileWhichBeatsTheDefaults) {
  TempDir dir;
  const std::string file = dir.file("ehatune.conf");
  write_bytes(file,
              "# a lab config\n"
              "port = 7000\n"
              "threads = 1   # inline comment\n"
              "queue-limit = 10\n"
              "retention = 30d\n"
              "db = \"" +
                  dir.file("lab.db") + "\"\n");
  const Outcome r = run_ehatune({"serve", "--print-config", "--config", file, "--port", "9000"},
                                {"EHATUNE_THREADS=3", "EHATUNE_CHECKPOINT_EVERY=5"});
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("# config file: " + file + " (flag --config)"), std::string::npos) << r.out;
  EXPECT_NE(line_of(r.out, "port").find("9000"), std::string::npos);
  EXPECT_NE(line_of(r.out, "port").find("# flag --port"), std::string::npos) << r.out;
  EXPECT_NE(line_of(r.out, "threads").find("= 3 "), std::string::npos) << r.out;
  EXPECT_NE(line_of(r.out, "threads").find("# environment EHATUNE_THREADS"), std::string::npos);
  EXPECT_NE(line_of(r.out, "queue-limit").find("# file " + file + ":4"), std::string::npos)
      << r.out;
  EXPECT_NE(line_of(r.out, "retention").find("= 30d"), std::string::npos);
  EXPECT_NE(line_of(r.out, "checkpoint-every").find("environment"), std::string::npos);
  EXPECT_NE(line_of(r.out, "db").find(dir.file("lab.db")), std::string::npos);
  EXPECT_NE(line_of(r.out, "max-running-jobs").find("# default"), std::string::npos);
  EXPECT_NE(line_of(r.out, "auth-tokens").find("authentication off"), std::string::npos);

  // The output is a config file itself: read back, it gives the same values.
  const std::string printed = dir.file("printed.conf");
  write_bytes(printed, r.out);
  const Outcome again = run_ehatune({"serve", "--print-config"}, {"EHATUNE_CONFIG=" + printed});
  ASSERT_EQ(again.status, 0) << again.err;
  for (const std::string name : {"port", "threads", "queue-limit", "retention", "db"}) {
    const std::string a = line_of(r.out, name);
    const std::string b = line_of(again.out, name);
    EXPECT_EQ(a.substr(0, a.find('#')), b.substr(0, b.find('#'))) << name;
  }
}

TEST(ServeConfig, TheExampleConfigOfDeployParses) {
  const std::string example = std::string(EHATUNE_SOURCE_DIR) + "/deploy/ehatune.conf.example";
  TempDir dir;
  // The example names an auth-tokens file of the installed system; point it at a test one.
  const std::string tokens = dir.file("tokens");
  write_bytes(tokens, "example-token-0123456789abcdef\n");
  const Outcome r =
      run_ehatune({"serve", "--print-config", "--config", example, "--auth-tokens", tokens});
  ASSERT_EQ(r.status, 0) << r.err;
  std::size_t from_file = 0;
  std::istringstream lines(r.out);
  for (std::string line; std::getline(lines, line);) {
    from_file += line.find("# file " + example) != std::string::npos;
  }
  EXPECT_GE(from_file, 5u) << r.out;
  EXPECT_NE(line_of(r.out, "auth-tokens").find("1 token(s)"), std::string::npos) << r.out;
}

TEST(ServeConfig, BadConfigFilesAndValuesAreRefusedWithWhereTheyCameFrom) {
  TempDir dir;
  const std::string file = dir.file("bad.conf");
  const auto error_of = [&](const std::string& text, const std::vector<std::string>& env = {}) {
    write_bytes(file, text);
    const Outcome r = run_ehatune({"serve", "--print-config", "--config", file}, env);
    EXPECT_EQ(r.status, 2) << text;
    return r.err;
  };
  EXPECT_NE(error_of("port = 1\ncolour = blue\n").find(file + ":2: unknown setting"),
            std::string::npos);
  EXPECT_NE(error_of("port 8080\n").find(file + ":1"), std::string::npos);
  EXPECT_NE(error_of("port = 1\nport = 2\n").find("set twice"), std::string::npos);
  EXPECT_NE(error_of("port = 99999\n").find(file + ":1"), std::string::npos);
  EXPECT_NE(error_of("retention = 30\n").find("30d"), std::string::npos);
  EXPECT_NE(error_of("checkpoint-every = 0\n").find("checkpoint-seconds"), std::string::npos);
  EXPECT_NE(error_of("", {"EHATUNE_CHECKPOINT_SECONDS=-1"}).find("EHATUNE_CHECKPOINT_SECONDS"),
            std::string::npos);
  const Outcome missing =
      run_ehatune({"serve", "--print-config", "--config", dir.file("none.conf")});
  EXPECT_EQ(missing.status, 2);
  EXPECT_NE(missing.err.find("cannot be read"), std::string::npos) << missing.err;
  const Outcome empty_tokens = [&] {
    write_bytes(dir.file("tokens"), "# none yet\n");
    return run_ehatune({"serve", "--print-config", "--auth-tokens", dir.file("tokens")});
  }();
  EXPECT_EQ(empty_tokens.status, 2);
  EXPECT_NE(empty_tokens.err.find("no tokens"), std::string::npos) << empty_tokens.err;
}

TEST(ServeConfig, TheDefaultDatabaseLivesInTheDataDirectory) {
  const Outcome systemd =
      run_ehatune({"serve", "--print-config"}, {"STATE_DIRECTORY=/var/lib/ehatune-x"});
  EXPECT_NE(line_of(systemd.out, "data-dir").find("= /var/lib/ehatune-x "), std::string::npos)
      << systemd.out;
  EXPECT_NE(line_of(systemd.out, "db").find("= /var/lib/ehatune-x/ehatune.db "), std::string::npos);
  // A data directory that does not exist yet is created (0700) with the database inside.
  TempDir dir;
  const std::string data = dir.file("state/ehatune");
  {
    EhatuneProcess serve({"serve", "--port", "0"}, {"EHATUNE_DATA_DIR=" + data});
    const std::string line = serve.read_line_matching(std::regex("job database"));
    EXPECT_NE(line.find(data + "/ehatune.db"), std::string::npos) << line << serve.log();
    serve.signal(SIGTERM);
    EXPECT_EQ(serve.wait(), 0);
  }
  EXPECT_TRUE(std::filesystem::exists(data + "/ehatune.db"));
  struct stat st {};
  ASSERT_EQ(::stat(data.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0700u);
}

TEST(ServeStore, ACorruptDatabaseIsAClearStartupErrorAndIsLeftAlone) {
  TempDir dir;
  const std::string db = dir.file("jobs.db");
  const std::string garbage(10000, '\x42');
  write_bytes(db, garbage);
  const Outcome r = run_ehatune({"serve", "--port", "0", "--db", db});
  EXPECT_EQ(r.status, 2);  // an exit, not a crash; the unit does not restart on 2
  EXPECT_NE(r.err.find("ehatune serve: job database " + db), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("left untouched"), std::string::npos) << r.err;
  EXPECT_EQ(r.out.find("listening"), std::string::npos);
  EXPECT_EQ(read_bytes(db), garbage);
}

TEST(ServeStore, OneServicePerDatabaseAndAClearErrorForAMissingDirectory) {
  TempDir dir;
  const std::string db = dir.file("jobs.db");
  ServeOnDatabase first(db);
  ASSERT_GT(first.port(), 0);
  const Outcome second = run_ehatune({"serve", "--port", "0", "--db", db});
  EXPECT_EQ(second.status, 2);
  EXPECT_NE(second.err.find("in use by another ehatune serve"), std::string::npos) << second.err;
  const Outcome nowhere =
      run_ehatune({"serve", "--port", "0", "--db", dir.file("no/such/dir/jobs.db")});
  EXPECT_EQ(nowhere.status, 2);
  EXPECT_NE(nowhere.err.find("no/such/dir/jobs.db"), std::string::npos) << nowhere.err;
}

TEST(ServeStore, BearerTokensFromAFile) {
  TempDir dir;
  const std::string tokens = dir.file("tokens");
  write_bytes(tokens, "# the lab\nserve-test-token-0123456789\n");
  ServeOnDatabase serve(":memory:", {"--auth-tokens", tokens});
  ASSERT_GT(serve.port(), 0) << serve.process().log();
  EXPECT_NE(serve.process().seen().find("authentication on (1 bearer token(s) from " + tokens),
            std::string::npos)
      << serve.process().seen();
  auto client = serve.client();
  EXPECT_EQ(client.Get("/v1/jobs")->status, 401);
  EXPECT_EQ(client.Get("/v1/jobs", {{"Authorization", "Bearer wrong-token-0123456789"}})->status,
            403);
  EXPECT_EQ(
      client.Get("/v1/jobs", {{"Authorization", "Bearer serve-test-token-0123456789"}})->status,
      200);
  EXPECT_EQ(client.Get("/healthz")->status, 200);

  // Rotated without a restart: SIGHUP reads the file again.
  const auto status_with = [&](const std::string& token) {
    return client.Get("/v1/jobs", {{"Authorization", "Bearer " + token}})->status;
  };
  write_bytes(tokens, "rotated-token-aaaaaaaaaaaa\nsecond-token-bbbbbbbbbbbb\n");
  serve.process().signal(SIGHUP);
  EXPECT_NE(serve.process()
                .read_line_matching(std::regex("SIGHUP"))
                .find("2 bearer token(s) from " + tokens + " in force"),
            std::string::npos)
      << serve.process().seen();
  EXPECT_EQ(status_with("serve-test-token-0123456789"), 403);
  EXPECT_EQ(status_with("rotated-token-aaaaaaaaaaaa"), 200);
  EXPECT_EQ(status_with("second-token-bbbbbbbbbbbb"), 200);
  // A file that went wrong keeps the tokens in force, and says why.
  write_bytes(tokens, "# emptied by mistake\n");
  serve.process().signal(SIGHUP);
  const std::string kept = serve.process().read_line_matching(std::regex("SIGHUP"));
  EXPECT_NE(kept.find("kept the tokens in force"), std::string::npos) << kept;
  EXPECT_NE(kept.find("no tokens"), std::string::npos) << kept;
  EXPECT_EQ(status_with("rotated-token-aaaaaaaaaaaa"), 200);
  EXPECT_EQ(client.Get("/v1/jobs")->status, 401);
}

TEST(ServeStore, SighupWithoutATokensFileChangesNothing) {
  ServeOnDatabase serve(":memory:");
  ASSERT_GT(serve.port(), 0) << serve.process().log();
  serve.process().signal(SIGHUP);
  EXPECT_NE(serve.process().read_line_matching(std::regex("SIGHUP")).find("nothing to reload"),
            std::string::npos);
  EXPECT_EQ(serve.client().Get("/v1/jobs")->status, 200);  // still open, still serving
  serve.process().signal(SIGTERM);
  EXPECT_EQ(serve.process().wait(), 0);
}

}  // namespace
}  // namespace ehatune::test
