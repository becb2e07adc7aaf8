// Replicas of the real `ehatune serve` on one PostgreSQL 15 database (started by the test), with
// short leases (2 s) and short jobs. Three replicas take 60 jobs submitted round-robin and one is
// killed with SIGKILL while it runs jobs: every acknowledged job ends succeeded, bit-identical to
// an in-process run_tuning of its spec, with a history of iterations 1..N (no gap, no duplicate),
// and only the killed replica's jobs were taken over (each once). A replica paused past its lease
// (SIGSTOP, SIGCONT) does not write into the job another replica took over. The database stopped
// and started again: submissions answer 503 with Retry-After meanwhile, nothing acknowledged is
// lost and the running jobs finish. A replica cut off from the database by the network (network
// namespaces and veth links; skipped with a message where they cannot be made) loses its job to
// another replica and rejoins once the link is back. Wall time about a minute.

#include <gtest/gtest.h>
#include <signal.h>

#include <map>
#include <nlohmann/json.hpp>
#include <set>

#include "postgres_test_support.hpp"
#include "serve_process.hpp"
#include "server_test_support.hpp"
#include "store_test_support.hpp"

namespace ehatune::test {
namespace {

using namespace std::chrono_literals;

/// A short job: `iterations` iterations of 6 particles on 0.1 s simulations.
json short_spec(std::uint64_t seed, std::size_t iterations = 8) {
  return json{{"name", "replica job " + std::to_string(seed)},
              {"simulation", {{"duration", 0.1}}},
              {"tuner", {{"particles", 6}, {"iterations", iterations}, {"seed", seed}}}};
}

/// What `ehatune tune` prints for `spec`, computed in-process, without elapsed_seconds.
const json& reference_of(const json& spec) {
  static std::map<std::string, json> cache;
  const std::string key = spec.dump();
  auto it = cache.find(key);
  if (it == cache.end())
    it = cache.emplace(key, reference_result(wire::parse_job_spec(spec))).first;
  return it->second;
}

std::vector<std::string> replica_flags(const std::string& name, std::size_t running = 2) {
  return {
      "--replica-id", name, "--lease-seconds", "2",   "--max-running-jobs", std::to_string(running),
      "--threads",    "1",  "--queue-limit",   "1000"};
}

/// A replica on `uri`.
std::unique_ptr<ServeOnDatabase> start_replica(const std::string& uri, const std::string& name,
                                               std::size_t running = 2) {
  auto r = std::make_unique<ServeOnDatabase>(uri, replica_flags(name, running));
  EXPECT_GT(r->port(), 0) << r->process().log();
  return r;
}

/// Jobs with a live lease of `owner`.
std::int64_t leases_of(const std::string& uri, const std::string& owner) {
  return sql(uri, "SELECT count(*) FROM jobs WHERE lease_owner = '" + owner +
                      "' AND status = 'running' AND lease_expires_at > clock_timestamp()")
      .integer(0, 0);
}

/// Waits until `pred()` or the timeout; its last answer.
template <class Pred>
bool eventually(Pred pred, std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < deadline) {
    if (pred()) return true;
    std::this_thread::sleep_for(20ms);
  }
  return pred();
}

std::int64_t count_status(const std::string& uri, const std::string& status) {
  return sql(uri, "SELECT count(*) FROM jobs WHERE status = '" + status + "'").integer(0, 0);
}

/// Every job of `ids` succeeded, with the reference result and a history 1..N without gaps.
void expect_all_bit_identical(httplib::Client& c, const std::string& uri,
                              const std::map<std::string, json>& specs) {
  for (const auto& [id, spec] : specs) {
    const json job = get_json(c, "/v1/jobs/" + id);
    ASSERT_EQ(job.at("status"), "succeeded") << id << ": " << job.dump();
    const json result = get_json(c, "/v1/jobs/" + id + "/result");
    EXPECT_EQ(without_elapsed(result), reference_of(spec)) << id << " differs";
    const std::size_t n = spec.at("tuner").at("iterations").get<std::size_t>();
    const auto h = sql(uri,
                       "SELECT count(*), min(iteration), max(iteration) FROM history WHERE "
                       "job = " +
                           id.substr(4));
    EXPECT_EQ(h.integer(0, 0), static_cast<std::int64_t>(n)) << id;
    EXPECT_EQ(h.integer(0, 1), 1) << id;
    EXPECT_EQ(h.integer(0, 2), static_cast<std::int64_t>(n)) << id;
    const json history = get_json(c, "/v1/jobs/" + id + "/history");
    const json& entries = history.is_array() ? history : history.at("history");
    ASSERT_EQ(entries.size(), n) << id;
    for (std::size_t i = 0; i < n; ++i) EXPECT_EQ(entries[i].at("iteration"), i + 1) << id;
  }
}

TEST(PostgresReplicas, ThreeReplicasOneKilledEveryJobSucceedsBitIdentical) {
  const std::string uri = shared_postgres().create_database();
  std::vector<std::unique_ptr<ServeOnDatabase>> replicas;
  for (const std::string name : {"r0", "r1", "r2"}) replicas.push_back(start_replica(uri, name));
  std::map<std::string, json> specs;
  std::vector<std::string> ids;
  for (std::uint64_t i = 0; i < 60; ++i) {
    const json spec = short_spec(1 + i % 6);
    auto c = replicas[i % 3]->client();
    const std::string id = submit(c, spec, {{"Idempotency-Key", "job-" + std::to_string(i)}});
    ASSERT_FALSE(id.empty());
    specs[id] = spec;
    ids.push_back(id);
  }
  {
    // Idempotency keys are global: the same key on another replica answers the same job.
    auto c = replicas[1]->client();
    const auto r = post_json(c, "/v1/jobs", short_spec(1).dump(), {{"Idempotency-Key", "job-0"}});
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 200);
    EXPECT_EQ(json::parse(r->body).at("id"), ids[0]);
  }
  // r2 dies while it holds leases.
  ASSERT_TRUE(eventually([&] { return leases_of(uri, "r2") >= 1; }, 30s));
  replicas[2]->process().kill9();
  // What it held when it died (nobody can have taken it yet: the leases last 2 s).
  const std::string held =
      sql(uri,
          "SELECT coalesce(string_agg(sequence::text, ',' ORDER BY sequence), '') FROM jobs "
          "WHERE lease_owner = 'r2' AND status IN ('queued', 'running')")
          .text(0, 0);
  // The survivors take its jobs once the leases run out, and finish everything.
  ASSERT_TRUE(eventually([&] { return count_status(uri, "succeeded") == 60; }, 90s))
      << sql(uri, "SELECT string_agg(sequence || ':' || status, ' ') FROM jobs").text(0, 0);
  auto c = replicas[0]->client();
  expect_all_bit_identical(c, uri, specs);
  // Taken over: the jobs r2 held, each once (a second claim would have bumped the generation
  // again; a replica that lost a lease writes nothing, so no job ends twice).
  const std::string taken =
      sql(uri,
          "SELECT coalesce(string_agg(sequence::text, ',' ORDER BY sequence), '') FROM jobs "
          "WHERE lease_generation > 1")
          .text(0, 0);
  EXPECT_FALSE(held.empty());
  EXPECT_EQ(taken, held);
  EXPECT_EQ(sql(uri, "SELECT max(lease_generation) FROM jobs").integer(0, 0), 2);
  // Every replica answers for every job, and shows its id and renewals in /metrics.
  auto c1 = replicas[1]->client();
  EXPECT_EQ(get_json(c1, "/v1/jobs/" + ids[2]).at("status"), "succeeded");
  const auto metrics = c1.Get("/metrics");
  ASSERT_TRUE(metrics);
  EXPECT_NE(metrics->body.find("ehatune_replica_info{replica=\"r1\"} 1"), std::string::npos);
  EXPECT_NE(metrics->body.find("ehatune_lease_renewals_total"), std::string::npos);
}

TEST(PostgresReplicas, APausedReplicaDoesNotCorruptTheJobAnotherTookOver) {
  const std::string uri = shared_postgres().create_database();
  auto a = start_replica(uri, "a", 1);
  json spec = short_spec(11, 20);
  spec["simulation"]["duration"] = 2.0;  // a few seconds of work
  auto ca = a->client();
  const std::string id = submit(ca, spec);
  ASSERT_TRUE(eventually(
      [&] { return sql(uri, "SELECT iteration FROM jobs WHERE sequence = 1").integer(0, 0) >= 2; },
      30s));
  a->process().signal(SIGSTOP);  // paused mid-job, past its lease
  auto b = start_replica(uri, "b", 1);
  ASSERT_TRUE(eventually(
      [&] { return sql(uri, "SELECT lease_owner FROM jobs WHERE sequence = 1").text(0, 0) == "b"; },
      20s))
      << sql(uri, "SELECT status || ' ' || iteration || ' ' || lease_owner FROM jobs").text(0, 0);
  std::this_thread::sleep_for(300ms);
  a->process().signal(SIGCONT);  // a wakes up and would write its next iteration
  auto cb = b->client();
  const json done = wait_until_finished(cb, id, 60s);
  EXPECT_EQ(done.at("status"), "succeeded");
  expect_all_bit_identical(cb, uri, {{id, spec}});
  // a stopped running it without writing, and is still a working replica.
  EXPECT_EQ(get_json(ca, "/readyz").at("status"), "ready");
  const json spec2 = short_spec(12, 4);
  const std::string id2 = submit(ca, spec2);
  EXPECT_EQ(wait_until_finished(ca, id2).at("status"), "succeeded");
}

TEST(PostgresReplicas, TheDatabaseGoesAwayAndComesBack) {
  PostgresServer server;  // its own: this test stops it
  const std::string uri = server.create_database();
  auto a = start_replica(uri, "a", 2);
  auto c = a->client();
  std::map<std::string, json> specs;
  for (std::uint64_t i = 0; i < 4; ++i) {
    const json spec = short_spec(20 + i, 30);
    specs[submit(c, spec)] = spec;
  }
  ASSERT_TRUE(eventually([&] { return leases_of(uri, "a") >= 1; }, 30s));
  server.stop();
  // Submissions are refused with Retry-After (nothing acknowledged that is not stored), and
  // /readyz reports the store, once the heartbeat has found the database gone.
  ASSERT_TRUE(eventually(
      [&] {
        const auto r = c.Get("/readyz");
        return r && r->status == 503;
      },
      10s));
  const auto refused = post_json(c, "/v1/jobs", short_spec(30).dump());
  ASSERT_TRUE(refused);
  EXPECT_EQ(refused->status, 503) << refused->body;
  EXPECT_FALSE(refused->get_header_value("Retry-After").empty());
  EXPECT_NE(refused->body.find("store_unavailable"), std::string::npos) << refused->body;
  std::this_thread::sleep_for(1500ms);
  server.start();
  ASSERT_TRUE(eventually(
      [&] {
        const auto r = c.Get("/readyz");
        return r && r->status == 200;
      },
      20s));
  for (const auto& [id, spec] : specs) {
    EXPECT_EQ(wait_until_finished(c, id, 90s).at("status"), "succeeded") << id;
  }
  expect_all_bit_identical(c, uri, specs);
  EXPECT_EQ(sql(uri, "SELECT count(*) FROM jobs").integer(0, 0), 4);
}

/// A test host: a network namespace joined to this one by a veth pair, host side `address_a`,
/// namespace side `address_b` (a /30 of its own). Removed with everything in it on scope exit.
class TestHost {
 public:
  TestHost(const std::string& name, const std::string& address_a, const std::string& address_b)
      : ns_(name), outer_(name + "o"), address_b_(address_b) {
    const std::string inner = name + "i";
    const bool ok =
        run_shell("ip netns add " + ns_ + " 2>/dev/null") == 0 &&
        run_shell("ip link add " + outer_ + " type veth peer name " + inner) == 0 &&
        run_shell("ip link set " + inner + " netns " + ns_) == 0 &&
        run_shell("ip addr add " + address_a + "/30 dev " + outer_) == 0 &&
        run_shell("ip link set " + outer_ + " up") == 0 &&
        run_shell("ip netns exec " + ns_ + " ip addr add " + address_b + "/30 dev " + inner) == 0 &&
        run_shell("ip netns exec " + ns_ + " ip link set " + inner + " up") == 0 &&
        run_shell("ip netns exec " + ns_ + " ip link set lo up") == 0;
    made_ = ok;
  }
  ~TestHost() {
    (void)run_shell("ip link del " + outer_ + " 2>/dev/null");
    (void)run_shell("ip netns del " + ns_ + " 2>/dev/null");
  }
  TestHost(const TestHost&) = delete;
  TestHost& operator=(const TestHost&) = delete;
  [[nodiscard]] bool made() const { return made_; }
  [[nodiscard]] const std::string& ns() const { return ns_; }
  [[nodiscard]] const std::string& address() const { return address_b_; }
  /// Takes the link down (the host is cut off) or up again.
  void link(bool up) const { (void)run_shell("ip link set " + outer_ + (up ? " up" : " down")); }

 private:
  std::string ns_;
  std::string outer_;
  std::string address_b_;
  bool made_ = false;
};

/// `ehatune serve` inside a test host, on `uri`, listening on its address.
class ReplicaOnHost {
 public:
  ReplicaOnHost(const TestHost& host, const std::string& uri, const std::string& name) {
    std::string args = "ip netns exec " + host.ns() + " " + EHATUNE_BINARY + " serve --host " +
                       host.address() + " --port 0 --db " + uri;
    for (const std::string& f : replica_flags(name, 1)) args += " " + f;
    log_ = ::testing::TempDir() + "ehatune_netns_" + name + "_" + std::to_string(::getpid());
    const int rc =
        run_shell(args + " >" + log_ + ".out 2>" + log_ + ".err & echo $! >" + log_ + ".pid");
    if (rc != 0) throw std::runtime_error("cannot start " + args);
    std::ifstream pid_file(log_ + ".pid");
    pid_file >> pid_;
    for (int i = 0; i < 300 && port_ < 0; ++i) {
      std::this_thread::sleep_for(20ms);
      std::ifstream out(log_ + ".out");
      std::string line;
      while (std::getline(out, line)) {
        if (const int p = listening_port(line); p > 0) port_ = p;
      }
    }
    host_ = host.address();
  }
  ~ReplicaOnHost() {
    if (pid_ > 0) ::kill(pid_, SIGKILL);
    for (const char* ext : {".out", ".err", ".pid"}) std::remove((log_ + ext).c_str());
  }
  ReplicaOnHost(const ReplicaOnHost&) = delete;
  ReplicaOnHost& operator=(const ReplicaOnHost&) = delete;
  [[nodiscard]] httplib::Client client() const {
    httplib::Client c(host_, port_);
    c.set_connection_timeout(2);
    c.set_read_timeout(10);
    return c;
  }
  [[nodiscard]] int port() const { return port_; }
  [[nodiscard]] std::string log() const { return read_bytes(log_ + ".err"); }

 private:
  std::string log_;
  std::string host_;
  pid_t pid_ = -1;
  int port_ = -1;
};

TEST(PostgresReplicas, AReplicaCutOffByTheNetworkLosesItsJobAndRejoins) {
  if (::geteuid() != 0) GTEST_SKIP() << "network namespaces need root (ip netns); not run";
  const std::string tag = std::to_string(::getpid() % 10000);
  const TestHost host_a("eha" + tag, "10.231.1.1", "10.231.1.2");
  const TestHost host_b("ehb" + tag, "10.231.2.1", "10.231.2.2");
  if (!host_a.made() || !host_b.made()) {
    GTEST_SKIP() << "network namespaces with veth links cannot be made here (ip netns add / ip "
                    "link add failed); the partition test did not run";
  }
  PostgresServer server("127.0.0.1,10.231.1.1,10.231.2.1", "host all all 10.231.0.0/16 trust");
  const std::string db = server.create_database_named();
  ReplicaOnHost a(host_a, server.uri_at("10.231.1.1", db), "a");
  ASSERT_GT(a.port(), 0) << a.log();
  const std::string uri = server.uri(db);
  json spec = short_spec(41, 20);
  spec["simulation"]["duration"] = 2.0;
  auto ca = a.client();
  const std::string id = submit(ca, spec);
  ASSERT_TRUE(eventually(
      [&] {
        const auto r = sql(uri, "SELECT lease_owner, iteration FROM jobs WHERE sequence = 1");
        return r.optional_text(0, 0) == "a" && r.integer(0, 1) >= 2;
      },
      30s));
  ReplicaOnHost b(host_b, server.uri_at("10.231.2.1", db), "b");  // a has the job
  ASSERT_GT(b.port(), 0) << b.log();
  host_a.link(false);  // a is cut off from the database (and from us)
  ASSERT_TRUE(eventually(
      [&] { return sql(uri, "SELECT lease_owner FROM jobs WHERE sequence = 1").text(0, 0) == "b"; },
      20s));
  auto cb = b.client();
  EXPECT_EQ(wait_until_finished(cb, id, 60s).at("status"), "succeeded");
  expect_all_bit_identical(cb, uri, {{id, spec}});
  EXPECT_EQ(sql(uri, "SELECT lease_generation FROM jobs WHERE sequence = 1").integer(0, 0), 2);
  // The link comes back: a rejoins without a restart and runs jobs again.
  host_a.link(true);
  ASSERT_TRUE(eventually(
      [&] {
        const auto r = ca.Get("/readyz");
        return r && r->status == 200;
      },
      20s))
      << a.log();
  std::map<std::string, json> more;
  for (std::uint64_t seed : {42, 43}) {
    json s2 = short_spec(seed, 10);
    s2["simulation"]["duration"] = 1.0;
    more[submit(ca, s2)] = s2;
  }
  for (const auto& [jid, s2] : more)
    EXPECT_EQ(wait_until_finished(cb, jid, 60s).at("status"), "succeeded");
  expect_all_bit_identical(cb, uri, more);
  EXPECT_GE(
      sql(uri, "SELECT count(*) FROM jobs WHERE lease_owner = 'a' AND sequence > 1").integer(0, 0),
      1)
      << "a took no job after it rejoined";
}

}  // namespace
}  // namespace ehatune::test
