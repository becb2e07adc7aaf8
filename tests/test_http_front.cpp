// The HTTP front under real clients (issue 9): hundreds of event-stream followers and half-open
// connections while /healthz, a status read and a submission answer; the header, keep-alive and
// connection limits with their answers; keep-alive connections serving several requests; ETag
// and 304 on job, history and result documents, history pages that follow a running job's
// entries; reads that answer while the store is blocked in
// a write, also when that write holds the only worker; uploads still arriving and heads that
// come in pieces; SIGTERM ending an open event stream with a `stopping` event. Functional, not
// timed: every wait is bounded, and nothing is asserted about how fast.

#include <gtest/gtest.h>

#include <fcntl.h>
#include <poll.h>
#include <sched.h>
#include <sys/resource.h>

#include <atomic>
#include <condition_variable>
#include <fstream>
#include <future>
#include <mutex>
#include <regex>

#include "ehatune/server/forwarding_job_store.hpp"
#include "ehatune/server/sqlite_job_store.hpp"
#include "serve_process.hpp"
#include "server_test_support.hpp"
#include "store_test_support.hpp"

namespace ehatune::test {
namespace {

using Clock = std::chrono::steady_clock;

/// Room for `n` descriptors in this process (the soft limit raised towards the hard one).
void need_descriptors(rlim_t n) {
  rlimit r{};
  ASSERT_EQ(::getrlimit(RLIMIT_NOFILE, &r), 0);
  if (r.rlim_cur < n) {
    r.rlim_cur = std::min(n, r.rlim_max);
    ASSERT_EQ(::setrlimit(RLIMIT_NOFILE, &r), 0);
  }
  ASSERT_GE(r.rlim_cur, n) << "the hard limit of open files is too low for this test";
}

/// A client connection on a raw socket, for what client libraries do not do: hold a request
/// half sent, keep hundreds of streams open, pipeline.
class Raw {
 public:
  explicit Raw(int port) {
    fd_ = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_port = htons(static_cast<std::uint16_t>(port));
    addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    connected_ = ::connect(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr) == 0;
  }
  ~Raw() {
    if (fd_ >= 0) ::close(fd_);
  }
  Raw(const Raw&) = delete;
  Raw& operator=(const Raw&) = delete;

  [[nodiscard]] bool connected() const { return connected_; }
  [[nodiscard]] int fd() const { return fd_; }
  void send(const std::string& bytes) const {
    ASSERT_EQ(::send(fd_, bytes.data(), bytes.size(), MSG_NOSIGNAL),
              static_cast<ssize_t>(bytes.size()));
  }
  /// Reads what is there now (after waiting up to `wait` for the first byte); false once the
  /// server closed the connection.
  bool pump(std::chrono::milliseconds wait = 0ms) {
    pollfd p{fd_, POLLIN, 0};
    if (::poll(&p, 1, static_cast<int>(wait.count())) <= 0) return !closed_;
    char chunk[16384];
    const ssize_t n = ::recv(fd_, chunk, sizeof chunk, MSG_DONTWAIT);
    if (n <= 0) {
      closed_ = true;
      return false;
    }
    data_.append(chunk, static_cast<std::size_t>(n));
    return true;
  }
  /// Reads until `text` arrived, the server closed, or the timeout passed.
  bool read_until(const std::string& text, std::chrono::milliseconds timeout = 30s) {
    const auto deadline = Clock::now() + timeout;
    while (data_.find(text) == std::string::npos) {
      if (Clock::now() >= deadline || !pump(50ms)) return data_.find(text) != std::string::npos;
    }
    return true;
  }
  /// Reads until the server closes (or the timeout passes); true when it closed.
  bool read_to_close(std::chrono::milliseconds timeout = 30s) {
    const auto deadline = Clock::now() + timeout;
    while (!closed_ && Clock::now() < deadline) pump(50ms);
    return closed_;
  }
  /// One whole answer with a Content-Length body off the front of what was read.
  std::string next_answer(std::chrono::milliseconds timeout = 30s) {
    const auto deadline = Clock::now() + timeout;
    for (;;) {
      const auto end = data_.find("\r\n\r\n");
      if (end != std::string::npos) {
        std::smatch m;
        const std::string head = data_.substr(0, end);
        std::size_t length = 0;
        if (std::regex_search(head, m, std::regex("Content-Length: (\\d+)", std::regex::icase))) {
          length = std::stoul(m[1]);
        }
        if (data_.size() >= end + 4 + length) {
          std::string answer = data_.substr(0, end + 4 + length);
          data_.erase(0, end + 4 + length);
          return answer;
        }
      }
      if (Clock::now() >= deadline || !pump(50ms)) return {};
    }
  }
  [[nodiscard]] const std::string& data() const { return data_; }

 private:
  int fd_ = -1;
  bool connected_ = false;
  bool closed_ = false;
  std::string data_;
};

/// Holds every job (it stays `running`) until opened, then runs it for real.
class Gate {
 public:
  server::TuningRunner runner() {
    return [this](const JobSpec& spec, const TuningControl& control) {
      {
        std::unique_lock lock(mutex_);
        opened_.wait(lock, [&] { return open_ || control.cancel.cancelled(); });
      }
      return run_tuning(spec, control);
    };
  }
  void open() {
    const std::lock_guard lock(mutex_);
    open_ = true;
    opened_.notify_all();
  }

 private:
  std::mutex mutex_;
  std::condition_variable opened_;
  bool open_ = false;
};

json wait_status(httplib::Client& c, const std::string& id, const std::string& status) {
  return wait_for_job(c, id, [&](const json& j) { return j.at("status") == status; });
}

std::string header_of(const std::string& answer, const std::string& name) {
  std::smatch m;
  if (!std::regex_search(answer, m, std::regex("\r\n" + name + ": ([^\r]*)", std::regex::icase))) {
    return {};
  }
  return m[1];
}

/// Resident memory of this process [KiB].
long resident_kib() {
  std::ifstream status("/proc/self/status");
  std::string line;
  while (std::getline(status, line)) {
    if (line.rfind("VmRSS:", 0) == 0) return std::stol(line.substr(6));
  }
  return -1;
}

TEST(HttpFront, ThreeHundredFollowersAndAHundredHalfOpenConnectionsLeaveTheServiceAnswering) {
  need_descriptors(2048);
  Gate gate;
  server::ServerConfig config = test_config();
  config.max_event_streams = 300;
  config.header_timeout = 60.0;  // the half-open connections stay for the whole test
  TestServer server(config, server::ServiceOptions{nullptr, nullptr, gate.runner()});
  httplib::Client c = server.client();
  const std::string a = submit(c, small_spec(4, 3, 0.02));
  const std::string b = submit(c, small_spec(4, 3, 0.02));
  wait_status(c, a, "running");
  wait_status(c, b, "running");

  const long rss_before = resident_kib();
  std::vector<std::unique_ptr<Raw>> followers;
  for (int i = 0; i < 300; ++i) {
    auto f = std::make_unique<Raw>(server.port());
    ASSERT_TRUE(f->connected()) << i;
    f->send("GET /v1/jobs/" + (i % 2 ? a : b) + "/events HTTP/1.1\r\nHost: t\r\n\r\n");
    followers.push_back(std::move(f));
  }
  for (auto& f : followers) ASSERT_TRUE(f->read_until("text/event-stream")) << f->data();
  const long rss_streams = resident_kib();
  std::vector<std::unique_ptr<Raw>> half_open;
  for (int i = 0; i < 100; ++i) {
    auto h = std::make_unique<Raw>(server.port());
    ASSERT_TRUE(h->connected()) << i;
    h->send("GET /healthz HTTP/1.1\r\nHost: t\r\n");  // and then nothing
    half_open.push_back(std::move(h));
  }
  std::cout << "[ memory  ] resident " << rss_before << " KiB before the followers, "
            << static_cast<double>(rss_streams - rss_before) / 300.0
            << " KiB more per follower (client and server side)\n";

  // Meanwhile: /healthz, a status read, a submission.
  const auto health = c.Get("/healthz");
  ASSERT_TRUE(health);
  EXPECT_EQ(health->status, 200);
  EXPECT_EQ(get_json(c, "/v1/jobs/" + a).at("status"), "running");
  const std::string queued = submit(c, small_spec(2, 1, 0.01));
  EXPECT_EQ(get_json(c, "/v1/jobs/" + queued).at("status"), "queued");
  const auto metrics = c.Get("/metrics");
  ASSERT_TRUE(metrics);
  EXPECT_NE(metrics->body.find("\nehatune_event_streams 300\n"), std::string::npos);
  EXPECT_NE(metrics->body.find("\nehatune_http_open_connections "), std::string::npos);

  // One follower more than max-event-streams: 503 with Retry-After, and the others go on.
  Raw extra(server.port());
  extra.send("GET /v1/jobs/" + a + "/events HTTP/1.1\r\nHost: t\r\n\r\n");
  const std::string refused = extra.next_answer();
  EXPECT_EQ(refused.rfind("HTTP/1.1 503", 0), 0u) << refused;
  EXPECT_EQ(header_of(refused, "Retry-After"), "5");
  EXPECT_NE(refused.find("\"too_many_streams\""), std::string::npos);

  // The jobs run: every follower sees all three iterations and the end.
  gate.open();
  for (auto& f : followers) {
    EXPECT_TRUE(f->read_until("event: end")) << f->data().substr(0, 400);
    EXPECT_NE(f->data().find("id: 3\nevent: iteration"), std::string::npos);
  }
  wait_until_finished(c, queued);
}

TEST(HttpFront, SlowHeadersAre408IdleKeepAliveClosesAndTheConnectionCapAnswers503) {
  server::ServerConfig config = test_config();
  config.header_timeout = 0.3;
  config.keep_alive_timeout = 0.3;
  config.max_connections = 3;
  TestServer server(config);

  Raw slow(server.port());
  slow.send("GET /healthz HTTP/1.1\r\nHost: t\r\n");
  const std::string timed_out = slow.next_answer();
  EXPECT_EQ(timed_out.rfind("HTTP/1.1 408", 0), 0u) << timed_out;
  EXPECT_NE(timed_out.find("\"request_timeout\""), std::string::npos);
  EXPECT_TRUE(slow.read_to_close());

  Raw idle(server.port());
  idle.send("GET /healthz HTTP/1.1\r\nHost: t\r\n\r\n");
  EXPECT_EQ(idle.next_answer().rfind("HTTP/1.1 200", 0), 0u);
  EXPECT_TRUE(idle.read_to_close()) << "an idle keep-alive connection stays open";

  {
    // Three silent connections hold the cap (the header limit ends them a little later).
    Raw h1(server.port()), h2(server.port()), h3(server.port());
    h1.send("G");
    h2.send("G");
    h3.send("G");
    std::this_thread::sleep_for(50ms);  // accepted before the fourth
    Raw over(server.port());
    over.send("GET /healthz HTTP/1.1\r\nHost: t\r\n\r\n");
    const std::string refused = over.next_answer();
    EXPECT_EQ(refused.rfind("HTTP/1.1 503", 0), 0u) << refused;
    EXPECT_EQ(header_of(refused, "Retry-After"), "5");
    EXPECT_NE(refused.find("\"too_many_connections\""), std::string::npos);
    EXPECT_TRUE(over.read_to_close());
  }
  // Once they are gone, connections are served again.
  httplib::Client c = server.client();
  const auto deadline = Clock::now() + 10s;
  int status = 0;
  while (status != 200 && Clock::now() < deadline) {
    const auto r = c.Get("/healthz");
    status = r ? r->status : 0;
    if (status != 200) std::this_thread::sleep_for(50ms);
  }
  EXPECT_EQ(status, 200);
}

/// A counter of /metrics.
std::uint64_t metric(httplib::Client& c, const std::string& name) {
  const auto r = c.Get("/metrics");
  EXPECT_TRUE(r);
  if (!r) return 0;
  std::smatch match;
  EXPECT_TRUE(std::regex_search(r->body, match, std::regex("\n" + name + " (\\d+)\n"))) << name;
  return match.empty() ? 0 : std::stoull(match[1]);
}

TEST(HttpFront, OneKeepAliveConnectionServesSeveralRequests) {
  TestServer server;
  httplib::Client c = server.client();
  const std::string id = submit(c, small_spec(2, 2, 0.01));
  wait_until_finished(c, id);
  const auto connections = [&] { return metric(c, "ehatune_http_connections_total"); };
  const std::size_t before = connections();

  Raw k(server.port());
  // One after the other, then two pipelined.
  for (const std::string& path :
       std::vector<std::string>{"/healthz", "/v1/jobs/" + id, "/v1/jobs/" + id + "/history"}) {
    k.send("GET " + path + " HTTP/1.1\r\nHost: t\r\n\r\n");
    const std::string answer = k.next_answer();
    EXPECT_EQ(answer.rfind("HTTP/1.1 200", 0), 0u) << path << ": " << answer;
    EXPECT_EQ(header_of(answer, "Connection"), "") << "the server wants to close";
  }
  k.send("GET /v1/jobs/" + id +
         "/result HTTP/1.1\r\nHost: t\r\n\r\nGET /readyz HTTP/1.1\r\n"
         "Host: t\r\n\r\n");
  const std::string result = k.next_answer();
  const std::string ready = k.next_answer();
  EXPECT_EQ(result.rfind("HTTP/1.1 200", 0), 0u);
  EXPECT_NE(result.find("\"history\""), std::string::npos);
  EXPECT_EQ(ready.rfind("HTTP/1.1 200", 0), 0u) << ready;
  EXPECT_NE(ready.find("\"ready\""), std::string::npos);
  // httplib's own client on one kept-alive connection.
  httplib::Client kept = server.client();
  kept.set_keep_alive(true);
  for (int i = 0; i < 5; ++i) {
    const auto r = kept.Get("/v1/jobs/" + id);
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 200);
  }
  // The raw connection, the keep-alive client and the /metrics reads (one connection each).
  EXPECT_EQ(connections(), before + 3);
}

TEST(HttpFront, JobHistoryAndResultCarryETagsAndIfNoneMatchAnswers304) {
  Gate gate;
  TestServer server(test_config(), server::ServiceOptions{nullptr, nullptr, gate.runner()});
  httplib::Client c = server.client();
  const std::string id = submit(c, small_spec(2, 2, 0.01));
  wait_status(c, id, "running");
  const std::string path = "/v1/jobs/" + id;
  const auto running = c.Get(path);
  ASSERT_TRUE(running);
  const std::string tag = running->get_header_value("ETag");
  EXPECT_EQ(tag.rfind("W/\"", 0), 0u) << tag;  // the elapsed time moves: a weak tag
  const auto same = c.Get(path, {{"If-None-Match", tag}});
  ASSERT_TRUE(same);
  EXPECT_EQ(same->status, 304);
  EXPECT_TRUE(same->body.empty());
  EXPECT_EQ(same->get_header_value("ETag"), tag);
  EXPECT_EQ(c.Get(path, {{"If-None-Match", "\"other\", " + tag}})->status, 304);
  EXPECT_EQ(c.Get(path, {{"If-None-Match", "*"}})->status, 304);

  gate.open();
  wait_until_finished(c, id);
  const auto done = c.Get(path, {{"If-None-Match", tag}});
  ASSERT_TRUE(done);
  EXPECT_EQ(done->status, 200) << "the job changed";
  EXPECT_NE(done->get_header_value("ETag"), tag);

  for (const std::string& doc :
       std::vector<std::string>{path + "/history?since=1", path + "/history", path + "/result"}) {
    const auto first = c.Get(doc);
    ASSERT_TRUE(first);
    ASSERT_EQ(first->status, 200) << doc;
    const std::string strong = first->get_header_value("ETag");
    EXPECT_EQ(strong.rfind("\"", 0), 0u) << doc << ": " << strong;
    const auto again = c.Get(doc, {{"If-None-Match", strong}});
    ASSERT_TRUE(again);
    EXPECT_EQ(again->status, 304) << doc;
    EXPECT_TRUE(again->body.empty());
    EXPECT_EQ(c.Get(doc, {{"If-None-Match", "\"stale\""}})->status, 200) << doc;
  }
  EXPECT_NE(c.Get(path + "/history?since=1")->get_header_value("ETag"),
            c.Get(path + "/history")->get_header_value("ETag"));
}

/// Lets a job's iterations through one at a time: after each one is recorded, its runner waits
/// for the next permit.
class Stepper {
 public:
  server::TuningRunner runner() {
    return [this](const JobSpec& spec, const TuningControl& control) {
      TuningControl stepped = control;
      stepped.on_iteration = [this, &control](const IterationReport& r, const SwarmState& s) {
        control.on_iteration(r, s);
        std::unique_lock lock(mutex_);
        permitted_.wait(lock, [&] { return permits_ > 0 || control.cancel.cancelled(); });
        if (permits_ > 0) --permits_;
      };
      return run_tuning(spec, stepped);
    };
  }
  void permit(int n = 1) {
    const std::lock_guard lock(mutex_);
    permits_ += n;
    permitted_.notify_all();
  }

 private:
  std::mutex mutex_;
  std::condition_variable permitted_;
  int permits_ = 0;
};

TEST(HttpFront, AHistoryPageFollowsEachNewEntryOfARunningJobAndStaysOnceItFinished) {
  Stepper stepper;
  TestServer server(test_config(), server::ServiceOptions{nullptr, nullptr, stepper.runner()});
  httplib::Client c = server.client();
  const std::string id = submit(c, small_spec(2, 4, 0.01));
  const std::string page = "/v1/jobs/" + id + "/history?since=0";
  std::vector<json> seen;  // the entries of each page, as iterations came
  std::string last_tag;
  for (int iteration = 1; iteration <= 4; ++iteration) {
    wait_for_job(c, id, [&](const json& j) {
      return j.at("progress").at("iteration").get<int>() >= iteration;
    });
    const auto first = c.Get(page);
    const auto again = c.Get(page);  // the same page, made once
    ASSERT_TRUE(first && again);
    EXPECT_EQ(again->body, first->body);
    EXPECT_EQ(again->get_header_value("ETag"), first->get_header_value("ETag"));
    EXPECT_NE(first->get_header_value("ETag"), last_tag) << "iteration " << iteration;
    last_tag = first->get_header_value("ETag");
    const json doc = json::parse(first->body);
    EXPECT_EQ(first->body, doc.dump());
    ASSERT_GE(doc.at("history").size(), static_cast<std::size_t>(iteration)) << first->body;
    for (std::size_t i = 0; i < seen.size(); ++i) {
      EXPECT_EQ(doc.at("history")[i], seen[i]) << "entry " << i << " changed";
    }
    seen.assign(doc.at("history").begin(), doc.at("history").end());
    stepper.permit();
  }
  stepper.permit(8);
  const json finished = wait_until_finished(c, id);
  EXPECT_EQ(finished.at("status"), "succeeded");
  const auto done = c.Get(page);
  const auto done_again = c.Get(page + "&format=json");
  ASSERT_TRUE(done && done_again);
  EXPECT_EQ(done_again->body, done->body);
  const json final_page = json::parse(done->body);
  EXPECT_EQ(final_page.at("status"), "succeeded");
  ASSERT_EQ(final_page.at("history").size(), 4u);
  for (std::size_t i = 0; i < 4; ++i) EXPECT_EQ(final_page.at("history")[i], seen[i]);
  const json result = get_json(c, "/v1/jobs/" + id + "/result");
  EXPECT_EQ(final_page.at("history"), result.at("history"));
}

/// A store whose insert() waits, once armed, until released: a submission stuck in a write.
class BlockingStore final : public server::ForwardingJobStore {
 public:
  using ForwardingJobStore::ForwardingJobStore;
  server::JobSummary insert(const server::NewJob& job) override {
    {
      std::unique_lock lock(mutex_);
      if (armed_) {
        entered_ = true;
        changed_.notify_all();
        changed_.wait(lock, [&] { return !armed_; });
      }
    }
    return ForwardingJobStore::insert(job);
  }
  void arm() {
    const std::lock_guard lock(mutex_);
    armed_ = true;
  }
  void wait_entered() {
    std::unique_lock lock(mutex_);
    changed_.wait_for(lock, 30s, [&] { return entered_; });
  }
  void release() {
    const std::lock_guard lock(mutex_);
    armed_ = false;
    changed_.notify_all();
  }

 private:
  std::mutex mutex_;
  std::condition_variable changed_;
  bool armed_ = false;
  bool entered_ = false;
};

/// A SQLite store in `dir` behind a BlockingStore.
std::unique_ptr<BlockingStore> blocking_sqlite_store(const TempDir& dir) {
  server::SqliteStoreOptions db;
  db.path = dir.file("jobs.db");
  return std::make_unique<BlockingStore>(server::open_sqlite_job_store(db));
}

TEST(HttpFront, ReadsAnswerWhileASubmissionIsStuckInTheStore) {
  TempDir dir;
  auto owned = blocking_sqlite_store(dir);
  BlockingStore* store = owned.get();
  TestServer server(test_config(), server::ServiceOptions{nullptr, std::move(owned), {}});
  httplib::Client c = server.client();
  const std::string done = submit(c, small_spec(2, 2, 0.01));
  wait_until_finished(c, done);

  store->arm();
  auto stuck = std::async(std::launch::async, [&] {
    httplib::Client s = server.client();
    const auto r = post_json(s, "/v1/jobs", small_spec(2, 1, 0.01).dump());
    return r ? r->status : 0;
  });
  store->wait_entered();
  for (const std::string& path :
       std::vector<std::string>{"/healthz", "/readyz", "/metrics", "/v1/jobs", "/v1/jobs/" + done,
                                "/v1/jobs/" + done + "/history", "/v1/jobs/" + done + "/result"}) {
    const auto r = c.Get(path);
    ASSERT_TRUE(r) << path;
    EXPECT_EQ(r->status, 200) << path << ": " << r->body;
  }
  EXPECT_EQ(stuck.wait_for(0s), std::future_status::timeout) << "the submission did not wait";
  store->release();
  EXPECT_EQ(stuck.get(), 201);
}

TEST(HttpFront, WithItsOnlyWorkerStuckInTheStoreReadsGetThreadsOfTheirOwn) {
  TempDir dir;
  auto owned = blocking_sqlite_store(dir);
  BlockingStore* store = owned.get();
  server::ServerConfig config = test_config();
  config.http_workers = 1;
  TestServer server(config, server::ServiceOptions{nullptr, std::move(owned), {}});
  httplib::Client c = server.client();
  const std::string done = submit(c, small_spec(2, 2, 0.01));
  wait_until_finished(c, done);
  const std::uint64_t stalled_before = metric(c, "ehatune_http_stalled_requests_total");

  // A submission whose head and body come in one segment: the one worker answers it, and waits
  // in the store.
  store->arm();
  Raw stuck(server.port());
  const std::string body = small_spec(2, 1, 0.01).dump();
  stuck.send(
      "POST /v1/jobs HTTP/1.1\r\nHost: t\r\nContent-Type: application/json\r\n"
      "Content-Length: " +
      std::to_string(body.size()) + "\r\n\r\n" + body);
  store->wait_entered();
  for (const std::string& path : std::vector<std::string>{"/healthz", "/readyz", "/v1/jobs/" + done,
                                                          "/v1/jobs/" + done + "/history"}) {
    const auto r = c.Get(path);
    ASSERT_TRUE(r) << path;
    EXPECT_EQ(r->status, 200) << path << ": " << r->body;
  }
  EXPECT_GE(metric(c, "ehatune_http_stalled_requests_total"), stalled_before + 4)
      << "the reads waited for the stuck worker and were moved to threads of their own";
  stuck.pump();
  EXPECT_TRUE(stuck.data().empty()) << "the submission did not wait: " << stuck.data();
  store->release();
  const std::string created = stuck.next_answer();
  EXPECT_EQ(created.rfind("HTTP/1.1 201", 0), 0u) << created;
}

TEST(HttpFront, AnUploadStillArrivingHasAThreadOfItsOwnAndHeadsMayComeInPieces) {
  server::ServerConfig config = test_config();
  config.http_workers = 1;
  TestServer server(config);
  httplib::Client c = server.client();
  const std::uint64_t own_before = metric(c, "ehatune_http_own_thread_requests_total");

  // Half a body: the upload waits for the rest on a thread of its own, not on the worker.
  Raw upload(server.port());
  const std::string body = small_spec(2, 1, 0.01).dump();
  upload.send(
      "POST /v1/jobs HTTP/1.1\r\nHost: t\r\nContent-Type: application/json\r\n"
      "Content-Length: " +
      std::to_string(body.size()) + "\r\n\r\n" + body.substr(0, body.size() / 2));
  // A head one byte at a time on another connection, then two requests pipelined in one
  // segment behind it (a POST with its body, then a GET): answered in order.
  Raw pieces(server.port());
  const std::string head = "GET /healthz HTTP/1.1\r\nHost: t\r\n\r\n";
  for (const char byte : head) {
    pieces.send(std::string(1, byte));
    std::this_thread::sleep_for(1ms);
  }
  const std::string healthy = pieces.next_answer();
  EXPECT_EQ(healthy.rfind("HTTP/1.1 200", 0), 0u) << healthy;
  const std::string simulate = json{{"simulation", {{"duration", 0.01}}}}.dump();
  pieces.send(
      "POST /v1/simulate HTTP/1.1\r\nHost: t\r\nContent-Type: application/json\r\n"
      "Content-Length: " +
      std::to_string(simulate.size()) + "\r\n\r\n" + simulate +
      "GET /v1/jobs?limit=1 HTTP/1.1\r\nHost: t\r\n\r\n");
  const std::string simulated = pieces.next_answer();
  EXPECT_EQ(simulated.rfind("HTTP/1.1 200", 0), 0u) << simulated;
  EXPECT_NE(simulated.find("\"metrics\""), std::string::npos) << simulated;
  const std::string listed = pieces.next_answer();
  EXPECT_EQ(listed.rfind("HTTP/1.1 200", 0), 0u) << listed;
  EXPECT_NE(listed.find("\"jobs\""), std::string::npos) << listed;

  upload.pump();
  EXPECT_TRUE(upload.data().empty()) << "answered before its body came: " << upload.data();
  upload.send(body.substr(body.size() / 2));
  const std::string created = upload.next_answer();
  EXPECT_EQ(created.rfind("HTTP/1.1 201", 0), 0u) << created;
  EXPECT_EQ(metric(c, "ehatune_http_own_thread_requests_total"), own_before + 1)
      << "the upload alone had a thread of its own";
}

/// Checks the history pages of a finished job against its result's history (what `ehatune
/// tune` prints for the same spec): every page is the canonical serialisation of its document
/// (the spliced entry texts are byte for byte what serialising the parsed entries gives), and
/// `since=N` pages and the event stream carry exactly the entries after N.
void expect_history_pages_match(httplib::Client& c, int port, const std::string& id,
                                const json& expected_history) {
  const std::size_t n = expected_history.size();
  ASSERT_GT(n, 2u);
  for (std::size_t since = 0; since <= n; ++since) {
    const auto r = c.Get("/v1/jobs/" + id + "/history?since=" + std::to_string(since));
    ASSERT_TRUE(r);
    ASSERT_EQ(r->status, 200) << r->body;
    const json doc = json::parse(r->body);
    EXPECT_EQ(r->body, doc.dump()) << "since=" << since;
    EXPECT_EQ(doc.at("since"), since);
    EXPECT_EQ(doc.at("next_since"), since < n ? n : since);
    EXPECT_EQ(doc.at("id"), id);
    ASSERT_EQ(doc.at("history").size(), n - since) << "since=" << since;
    for (std::size_t i = since; i < n; ++i) {
      EXPECT_EQ(doc.at("history")[i - since].dump(), expected_history[i].dump())
          << "since=" << since << ", entry " << i;
    }
  }
  // The event stream: one `iteration` event per entry after N, its data the entry's text.
  const std::size_t since = n / 2;
  Raw follower(port);
  follower.send("GET /v1/jobs/" + id + "/events?since=" + std::to_string(since) +
                " HTTP/1.1\r\nHost: t\r\n\r\n");
  ASSERT_TRUE(follower.read_until("event: end")) << follower.data();
  std::string expected_events;
  for (std::size_t i = since; i < n; ++i) {
    expected_events += "id: " + std::to_string(i + 1) +
                       "\nevent: iteration\ndata: " + expected_history[i].dump() + "\n\n";
  }
  EXPECT_NE(follower.data().find(expected_events), std::string::npos) << follower.data();
}

TEST(HttpFront, HistoryPagesSpliceTheRecordedEntriesByteForByte) {
  TempDir dir;
  server::SqliteStoreOptions db;
  db.path = dir.file("jobs.db");
  const json spec = small_spec(2, 6, 0.01);
  TestServer server(test_config(),
                    server::ServiceOptions{nullptr, server::open_sqlite_job_store(db), {}});
  httplib::Client c = server.client();
  const std::string id = submit(c, spec);
  ASSERT_EQ(wait_until_finished(c, id).at("status"), "succeeded");
  json expected = reference_result(wire::parse_job_spec(spec));
  const json result = get_json(c, "/v1/jobs/" + id + "/result");
  EXPECT_EQ(result.at("history"), expected.at("history"));
  expect_history_pages_match(c, server.port(), id, expected.at("history"));
  // The result is the stored text, sent unchanged: the canonical serialisation of its document.
  const auto r = c.Get("/v1/jobs/" + id + "/result");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->body, json::parse(r->body).dump());
  // The job document, made once per version of the job, with its clock fields filled in.
  const auto j = c.Get("/v1/jobs/" + id);
  ASSERT_TRUE(j);
  EXPECT_EQ(j->body, json::parse(j->body).dump());
}

TEST(HttpFront, HistoryPagesAfterARestartResumedTheJobFromTheFileStore) {
  TempDir dir;
  server::SqliteStoreOptions db;
  db.path = dir.file("jobs.db");
  const json spec = small_spec(2, 8, 0.01);
  std::string id;
  {
    // The first service's job stops after its third iteration until the shutdown asks it to
    // stop: it stays running in the store, resumable from that iteration's checkpoint.
    server::TuningRunner held = [](const JobSpec& s, const TuningControl& control) {
      TuningControl c = control;
      c.on_iteration = [control](const IterationReport& r, const SwarmState& swarm) {
        control.on_iteration(r, swarm);
        const auto deadline = Clock::now() + 30s;
        while (r.iteration == 3 && !control.cancel.cancelled() && Clock::now() < deadline) {
          std::this_thread::sleep_for(1ms);
        }
      };
      return run_tuning(s, c);
    };
    TestServer first(test_config(),
                     server::ServiceOptions{nullptr, server::open_sqlite_job_store(db), held});
    httplib::Client c = first.client();
    id = submit(c, spec);
    const json job = wait_for_job(c, id, [](const json& j) {
      return is_finished(j) || j.at("progress").at("iteration").get<std::size_t>() >= 3;
    });
    ASSERT_EQ(job.at("status"), "running") << job.dump();
  }  // a graceful shutdown: the job stays running, resumable from its last checkpoint
  TestServer second(test_config(),
                    server::ServiceOptions{nullptr, server::open_sqlite_job_store(db), {}});
  EXPECT_EQ(second.service().jobs().recovery().resumed, 1u);
  httplib::Client c = second.client();
  ASSERT_EQ(wait_until_finished(c, id).at("status"), "succeeded");
  const json expected = reference_result(wire::parse_job_spec(spec));
  expect_history_pages_match(c, second.port(), id, expected.at("history"));
}

TEST(HttpFront, WorkerNiceIdleRunsTheJobRunnersSchedIdle) {
  server::ServerConfig config = test_config();
  server::apply_setting(config, "worker-nice", "idle", "test");
  EXPECT_TRUE(config.worker_idle);
  EXPECT_EQ(server::setting_value(config, "worker-nice"), "idle");
  std::atomic<int> policy{-1};
  server::TuningRunner runner = [&](const JobSpec& spec, const TuningControl& control) {
    policy = ::sched_getscheduler(0);  // on the runner thread
    return run_tuning(spec, control);
  };
  TestServer server(config, server::ServiceOptions{nullptr, nullptr, runner});
  httplib::Client c = server.client();
  const std::string id = submit(c, small_spec(2, 2, 0.01));
  EXPECT_EQ(wait_until_finished(c, id).at("status"), "succeeded");
  EXPECT_EQ(policy.load(), SCHED_IDLE);
}

TEST(HttpFront, SigtermEndsAnOpenEventStreamWithAStoppingEventAndExits) {
  TempDir dir;
  ServeOnDatabase serve(dir.file("jobs.db"));
  ASSERT_GT(serve.port(), 0);
  httplib::Client c = serve.client();
  // Long enough to be running when the signal comes: hundreds of iterations.
  const std::string id = submit(c, small_spec(4, 500, 0.05));
  Raw follower(serve.port());
  follower.send("GET /v1/jobs/" + id + "/events HTTP/1.1\r\nHost: t\r\n\r\n");
  ASSERT_TRUE(follower.read_until("event: iteration")) << follower.data();
  Raw idle(serve.port());  // an idle keep-alive connection does not hold the exit up
  idle.send("GET /healthz HTTP/1.1\r\nHost: t\r\n\r\n");
  ASSERT_EQ(idle.next_answer().rfind("HTTP/1.1 200", 0), 0u);

  const auto signalled = Clock::now();
  serve.process().signal(SIGTERM);
  EXPECT_TRUE(follower.read_until("0\r\n\r\n", 10s)) << follower.data();  // the stream's end
  EXPECT_NE(follower.data().find("event: stopping\ndata: "), std::string::npos) << follower.data();
  EXPECT_EQ(serve.process().wait(30s), 0) << serve.process().log();
  std::cout << "[ timing  ] exited "
            << std::chrono::duration<double>(Clock::now() - signalled).count()
            << " s after SIGTERM with a job running\n";
  EXPECT_TRUE(idle.read_to_close(1s));
}

}  // namespace
}  // namespace ehatune::test
