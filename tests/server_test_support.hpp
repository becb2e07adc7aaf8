#pragma once
// Helpers for the tests that start the real service in-process on an ephemeral loopback port and
// talk to it with httplib::Client (or raw sockets for requests a client library would not send).

#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>
#include <chrono>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>

#include "ehatune/server/service.hpp"
// After Eigen (through the core headers): httplib.h brings <resolv.h>, whose `_res` macro
// breaks Eigen.
#include <httplib.h>

namespace ehatune::test {

using nlohmann::json;
using namespace std::chrono_literals;

/// Two TBB threads, K = 2, a queue of 16: what the job tests need, on two cores.
inline server::ServerConfig test_config() {
  server::ServerConfig c;
  c.host = "127.0.0.1";
  c.port = 0;
  c.threads = 2;
  c.max_running_jobs = 2;
  c.queue_limit = 16;
  return c;
}

/// A small tuning job: `particles` x `iterations` runs of `duration` seconds (1e-5 s steps).
inline json small_spec(int particles = 4, int iterations = 5, double duration = 0.05) {
  return json{{"simulation", {{"duration", duration}}},
              {"tuner", {{"particles", particles}, {"iterations", iterations}}}};
}

/// The service, bound to 127.0.0.1:<any port>, listening in a thread; shut down on scope exit.
class TestServer {
 public:
  explicit TestServer(server::ServerConfig config = test_config(),
                      server::ServiceOptions options = {}) {
    options.access_log = &log_;
    service_ = std::make_unique<server::Service>(std::move(config), std::move(options));
    port_ = service_->bind();
    thread_ = std::thread([this] { service_->listen(); });
  }
  ~TestServer() { stop(); }
  TestServer(const TestServer&) = delete;
  TestServer& operator=(const TestServer&) = delete;

  /// Graceful shutdown (idempotent); the access log is complete afterwards.
  void stop() {
    if (!thread_.joinable()) return;
    service_->shutdown();
    thread_.join();
  }

  [[nodiscard]] int port() const { return port_; }
  [[nodiscard]] std::string base_url() const { return "http://127.0.0.1:" + std::to_string(port_); }
  [[nodiscard]] server::Service& service() { return *service_; }
  /// Read after stop().
  [[nodiscard]] std::string access_log() const { return log_.str(); }

  [[nodiscard]] httplib::Client client() const {
    httplib::Client c("127.0.0.1", port_);
    c.set_connection_timeout(5);
    c.set_read_timeout(60);
    c.set_write_timeout(10);
    c.set_decompress(false);
    return c;
  }

 private:
  std::ostringstream log_;
  std::unique_ptr<server::Service> service_;
  int port_ = -1;
  std::thread thread_;
};

/// POSTs JSON text.
inline httplib::Result post_json(httplib::Client& client, const std::string& path,
                                 const std::string& body, const httplib::Headers& headers = {}) {
  return client.Post(path.c_str(), headers, body, "application/json");
}

/// The body of a result as JSON (fails the test when there is no answer).
inline json body_of(const httplib::Result& r) {
  if (!r) {
    ADD_FAILURE() << "no answer: " << httplib::to_string(r.error());
    return json();
  }
  return json::parse(r->body);
}

/// Submits a spec and returns its job id (fails the test unless the answer is 201).
inline std::string submit(httplib::Client& client, const json& spec,
                          const httplib::Headers& headers = {}) {
  const auto r = post_json(client, "/v1/jobs", spec.dump(), headers);
  if (!r || r->status != 201) {
    ADD_FAILURE() << "submit failed: " << (r ? r->status : -1) << " " << (r ? r->body : "");
    return {};
  }
  return json::parse(r->body).at("id").get<std::string>();
}

/// GET as JSON.
inline json get_json(httplib::Client& client, const std::string& path) {
  return body_of(client.Get(path.c_str()));
}

/// Polls a job every few milliseconds until `done(job)` or the deadline; returns the last view.
inline json wait_for_job(httplib::Client& client, const std::string& id,
                         const std::function<bool(const json&)>& done,
                         std::chrono::milliseconds timeout = 60s) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  json job;
  while (std::chrono::steady_clock::now() < deadline) {
    job = get_json(client, "/v1/jobs/" + id);
    if (done(job)) return job;
    std::this_thread::sleep_for(5ms);
  }
  ADD_FAILURE() << "job " << id << " did not get there in time: " << job.dump();
  return job;
}

inline bool is_finished(const json& job) {
  const std::string s = job.at("status").get<std::string>();
  return s == "succeeded" || s == "failed" || s == "cancelled";
}

inline json wait_until_finished(httplib::Client& client, const std::string& id,
                                std::chrono::milliseconds timeout = 60s) {
  return wait_for_job(client, id, is_finished, timeout);
}

/// An answer read off a raw socket.
struct RawResponse {
  int status = 0;
  std::string head;  ///< status line and headers
  std::string body;
  [[nodiscard]] std::string header(const std::string& name) const {
    std::istringstream lines(head);
    std::string line;
    const std::string key = name + ":";
    while (std::getline(lines, line)) {
      if (line.size() >= key.size() && strncasecmp(line.c_str(), key.c_str(), key.size()) == 0) {
        std::string v = line.substr(key.size());
        v.erase(0, v.find_first_not_of(' '));
        if (!v.empty() && v.back() == '\r') v.pop_back();
        return v;
      }
    }
    return {};
  }
};

/// Sends `bytes` as they are and reads until the server closes (send `Connection: close`).
/// Bodies of chunked answers are not de-chunked.
inline RawResponse raw_request(int port, const std::string& bytes) {
  RawResponse out;
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<std::uint16_t>(port));
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  timeval timeout{20, 0};
  ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &timeout, sizeof timeout);
  ::setsockopt(fd, SOL_SOCKET, SO_SNDTIMEO, &timeout, sizeof timeout);
  if (::connect(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) != 0) {
    ::close(fd);
    ADD_FAILURE() << "cannot connect to port " << port;
    return out;
  }
  std::size_t sent = 0;
  while (sent < bytes.size()) {
    const ssize_t n = ::send(fd, bytes.data() + sent, bytes.size() - sent, MSG_NOSIGNAL);
    if (n <= 0) break;  // the server may answer and close before reading everything
    sent += static_cast<std::size_t>(n);
  }
  // Read until the server closes, or the answer is complete by its Content-Length (after a
  // request it cannot parse, cpp-httplib answers but keeps the connection open).
  std::string response;
  char buffer[65536];
  for (;;) {
    const ssize_t n = ::recv(fd, buffer, sizeof buffer, 0);
    if (n <= 0) break;
    response.append(buffer, static_cast<std::size_t>(n));
    const auto end = response.find("\r\n\r\n");
    if (end == std::string::npos) continue;
    out.head = response.substr(0, end);
    const std::string length = out.header("Content-Length");
    if (!length.empty() && response.size() >= end + 4 + std::stoul(length)) break;
  }
  ::close(fd);
  const auto end = response.find("\r\n\r\n");
  out.head = response.substr(0, end);
  if (end != std::string::npos) out.body = response.substr(end + 4);
  if (response.size() > 12 && response.starts_with("HTTP/1.")) {
    out.status = std::stoi(response.substr(9, 3));
  }
  return out;
}

}  // namespace ehatune::test
