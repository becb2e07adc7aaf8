#pragma once
// A real PostgreSQL 15 server for the tests: initdb into a temporary directory (as `nobody` when
// the tests run as root, since PostgreSQL refuses to run as root), started with pg_ctl on a free
// 127.0.0.1 port, stopped and removed on scope exit. Each test takes a fresh database of it.

#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>

#include "postgres_connection.hpp"

namespace ehatune::test {

/// Where Debian's postgresql-15 installs its server programs.
inline const std::string kPostgresBin = "/usr/lib/postgresql/15/bin";

/// A free TCP port on 127.0.0.1 (bound, read, released).
inline int free_loopback_port() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = 0;
  socklen_t n = sizeof a;
  if (::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0 ||
      ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &n) != 0) {
    ::close(fd);
    throw std::runtime_error("no free port");
  }
  ::close(fd);
  return ntohs(a.sin_port);
}

/// Runs a shell command; its exit status.
inline int run_shell(const std::string& command) {
  const int rc = std::system(command.c_str());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

class PostgresServer {
 public:
  /// initdb and start on `host` (loopback, or a comma-separated list of test-host addresses)
  /// and a free port; `hba` lines are added to pg_hba.conf (e.g. trust for a test subnet).
  explicit PostgresServer(std::string host = "127.0.0.1", const std::string& hba = "")
      : host_(std::move(host)) {
    std::string pattern = ::testing::TempDir() + "ehatune_pg_XXXXXX";
    if (!::mkdtemp(pattern.data())) throw std::runtime_error("mkdtemp failed");
    dir_ = pattern;
    as_ = ::geteuid() == 0 ? "runuser -u nobody -- " : "";
    if (!as_.empty() && ::chown(dir_.c_str(), 65534, 65534) != 0) {
      throw std::runtime_error("cannot give " + dir_ + " to nobody");
    }
    port_ = free_loopback_port();
    const int rc =
        run_shell(as_ + kPostgresBin + "/initdb -D " + data() +
                  " -U ehatune -A trust -E UTF8 --no-sync >" + dir_ + "/initdb.log 2>&1");
    if (rc != 0) throw std::runtime_error("initdb failed: " + log("initdb.log"));
    if (!hba.empty()) {
      std::ofstream conf(data() + "/pg_hba.conf", std::ios::app);
      conf << hba << "\n";
    }
    start();
  }
  ~PostgresServer() {
    stop();
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }
  PostgresServer(const PostgresServer&) = delete;
  PostgresServer& operator=(const PostgresServer&) = delete;

  /// Starts (again) on the same port and data; waits until it accepts connections.
  void start() {
    const std::string options = "-c listen_addresses=" + host_ + " -p " + std::to_string(port_) +
                                " -k " + dir_ + " -c fsync=off -c max_connections=200";
    const int rc = run_shell(as_ + kPostgresBin + "/pg_ctl -D " + data() + " -l " + dir_ +
                             "/server.log -w -t 60 -o '" + options + "' start >/dev/null 2>&1");
    if (rc != 0) throw std::runtime_error("pg_ctl start failed: " + log("server.log"));
    running_ = true;
  }
  /// Stops it (fast: connections are closed); idempotent.
  void stop() {
    if (!running_) return;
    (void)run_shell(as_ + kPostgresBin + "/pg_ctl -D " + data() +
                    " -m fast -w -t 60 stop >/dev/null 2>&1");
    running_ = false;
  }

  /// The URI of the maintenance database `postgres`, or of `db` (on the first address).
  [[nodiscard]] std::string uri(const std::string& db = "postgres") const {
    return uri_at(host_.substr(0, host_.find(',')), db);
  }
  /// The URI of `db` on one of the addresses it listens on.
  [[nodiscard]] std::string uri_at(const std::string& address, const std::string& db) const {
    return "postgresql://ehatune@" + address + ":" + std::to_string(port_) + "/" + db;
  }
  /// A new empty database; its URI.
  std::string create_database() { return uri(create_database_named()); }
  /// A new empty database; its name.
  std::string create_database_named() {
    static std::atomic<int> counter{0};
    std::string name = "t";
    name += std::to_string(::getpid());
    name += '_';
    name += std::to_string(counter++);
    server::detail::pg::ConnectOptions o;
    o.uri = uri();
    server::detail::pg::Connection c(o);
    (void)c.exec("CREATE DATABASE " + name);
    return name;
  }
  [[nodiscard]] int port() const { return port_; }
  [[nodiscard]] const std::string& host() const { return host_; }
  [[nodiscard]] std::string log(const std::string& file = "server.log") const {
    std::ifstream in(dir_ + "/" + file);
    std::ostringstream s;
    s << in.rdbuf();
    return s.str();
  }

 private:
  [[nodiscard]] std::string data() const { return dir_ + "/data"; }

  std::string host_;
  std::string dir_;
  std::string as_;
  int port_ = 0;
  bool running_ = false;
};

/// One server for the whole test program (started on first use, stopped at exit).
inline PostgresServer& shared_postgres() {
  static PostgresServer server;
  return server;
}

/// Runs one SQL statement on `uri`; the result.
inline server::detail::pg::Result sql(const std::string& uri, const std::string& statement) {
  server::detail::pg::ConnectOptions o;
  o.uri = uri;
  server::detail::pg::Connection c(o);
  return c.exec(statement);
}

}  // namespace ehatune::test
