#pragma once
// The service's HTTP front: how connections are accepted, read and kept, around cpp-httplib's
// request parsing and routing (Server::process_request).
//
// Serving model. Every open connection has its own thread (a thread pool that grows on demand
// up to the connection cap and shrinks back to `warm_threads` when idle), so a connection that
// waits (an event stream following a job, a keep-alive client between requests, a slow client)
// never delays another one. The limits that keep that bounded:
//  - max_connections: connections open at once; one more is answered 503 with Retry-After and
//    closed (on TLS it is closed without an answer: no handshake is spent on it);
//  - header_timeout: the request line and headers must arrive within this time of the request's
//    first byte (slowloris), else 408 and close;
//  - keep_alive_timeout: an idle keep-alive connection is closed after this long;
//  - io_timeout: a body read or an answer write that makes no progress for this long ends the
//    connection.
// Idle connections wait in poll() (no busy polling) on their socket and on a wake-up descriptor
// that stop() raises, so a shutdown closes them at once.
//
// TLS (optional): an SSL_CTX from the certificate and key files; the handshake must complete
// within header_timeout.

#include <sys/types.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <functional>
#include <list>
#include <mutex>
#include <string>
#include <thread>

// After Eigen (through the core headers): <resolv.h>, which httplib.h includes, defines `_res`.
#include <httplib.h>
#include <openssl/ssl.h>

namespace ehatune::server::detail {

struct FrontLimits {
  std::size_t max_connections = 1024;                  ///< open at once; beyond: 503 + Retry-After
  std::chrono::milliseconds header_timeout{5000};      ///< request line + headers
  std::chrono::milliseconds keep_alive_timeout{5000};  ///< idle between requests
  std::chrono::milliseconds io_timeout{10000};         ///< a body read / answer write stalled
  std::size_t warm_threads = 16;                       ///< connection threads kept when idle
  int retry_after_seconds = 5;
};

/// Counters for /metrics.
struct FrontStats {
  std::size_t open_connections = 0;
  std::uint64_t accepted_connections = 0;
  std::uint64_t refused_connections = 0;  ///< over max_connections
  std::uint64_t header_timeouts = 0;      ///< 408: headers too slow
};

/// A thread per connection: grows on demand up to `max_threads`, keeps `warm` idle threads.
class ConnectionThreads final : public httplib::TaskQueue {
 public:
  ConnectionThreads(std::size_t warm, std::size_t max_threads);
  ~ConnectionThreads() override;
  void enqueue(std::function<void()> fn) override;
  void shutdown() override;

 private:
  void work();
  void reap();  // joins the threads that ended; under mutex_

  std::size_t warm_;
  std::size_t max_threads_;
  std::mutex mutex_;
  std::condition_variable ready_;
  std::deque<std::function<void()>> jobs_;
  std::list<std::thread> threads_;
  std::list<std::thread> ended_;
  std::size_t idle_ = 0;
  bool stop_ = false;
};

class FrontServer final : public httplib::Server {
 public:
  /// `tls`: nullptr for plain HTTP; otherwise the server owns it (SSL_CTX_free).
  FrontServer(FrontLimits limits, SSL_CTX* tls);
  ~FrontServer() override;
  FrontServer(const FrontServer&) = delete;
  FrontServer& operator=(const FrontServer&) = delete;

  /// Call after bind: a listen backlog that takes a burst of connections.
  void widen_backlog(int backlog);
  /// Idle keep-alive connections and requests still being read end at once; answers in flight
  /// (event streams included) go on. Then stop() closes the listener.
  void wake_all();
  [[nodiscard]] FrontStats stats() const;
  [[nodiscard]] bool tls() const { return tls_ != nullptr; }

 private:
  bool process_and_close_socket(socket_t sock) override;
  void refuse(socket_t sock);

  FrontLimits limits_;
  SSL_CTX* tls_;
  int wake_fd_ = -1;  // eventfd, readable once wake_all() ran
  std::atomic<std::size_t> open_{0};
  std::atomic<std::uint64_t> accepted_{0};
  std::atomic<std::uint64_t> refused_{0};
  std::atomic<std::uint64_t> header_timeouts_{0};
};

/// An SSL_CTX for a server certificate (chain) and private key in PEM files, TLS 1.2 at least.
/// Throws std::invalid_argument naming the file and OpenSSL's reason.
[[nodiscard]] SSL_CTX* make_tls_context(const std::string& cert_file, const std::string& key_file);

}  // namespace ehatune::server::detail
