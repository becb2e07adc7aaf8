#pragma once
// The service's HTTP front: how connections are accepted, read and kept, around cpp-httplib's
// request parsing and routing (Server::process_request).
//
// Serving model. Plain connections between requests wait in one epoll set, costing no thread;
// a request whose head is in is answered by one of a few worker threads, in arrival order
// (ConnectionPoller, connection_poller.hpp). Requests that hold a thread for long get one of
// their own from a pool that grows on demand: event streams, bodies still arriving, and
// requests the busy workers left waiting past a stall limit (a worker stuck in a slow store).
// TLS connections keep a thread each for their whole life (blocking OpenSSL reads and writes).
// The limits that keep that bounded:
//  - max_connections: connections open at once; one more is answered 503 with Retry-After and
//    closed (on TLS it is closed without an answer: no handshake is spent on it);
//  - header_timeout: the request line and headers must arrive within this time of the request's
//    first byte (slowloris), else 408 and close;
//  - keep_alive_timeout: an idle keep-alive connection is closed after this long;
//  - io_timeout: a body read or an answer write that makes no progress for this long ends the
//    connection.
// A shutdown closes waiting connections at once; reads in progress end on a wake-up
// descriptor that stop raises.
//
// TLS (optional): an SSL_CTX from the certificate and key files; the handshake must complete
// within header_timeout.

#include <sys/types.h>

#include <atomic>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <string_view>

// After Eigen (through the core headers): <resolv.h>, which httplib.h includes, defines `_res`.
#include <httplib.h>
#include <openssl/ssl.h>

#include "connection_poller.hpp"
#include "connection_stream.hpp"

namespace ehatune::server::detail {

struct FrontLimits {
  std::size_t max_connections = 1024;                  ///< open at once; beyond: 503 + Retry-After
  std::chrono::milliseconds header_timeout{5000};      ///< request line + headers
  std::chrono::milliseconds keep_alive_timeout{5000};  ///< idle between requests
  std::chrono::milliseconds io_timeout{10000};         ///< a body read / answer write stalled
  std::size_t warm_threads = 16;                       ///< connection threads kept when idle
  std::size_t workers = 2;  ///< threads answering the requests of plain connections
  int retry_after_seconds = 5;
};

/// Counters for /metrics.
struct FrontStats {
  std::size_t open_connections = 0;
  std::uint64_t accepted_connections = 0;
  std::uint64_t refused_connections = 0;  ///< over max_connections
  std::uint64_t header_timeouts = 0;      ///< 408: headers too slow
  std::uint64_t own_thread_requests = 0;  ///< event streams, bodies still arriving (plain HTTP)
  std::uint64_t stalled_requests = 0;     ///< left waiting by busy workers, then given a thread
};

class FrontServer final : public httplib::Server {
 public:
  /// `tls`: nullptr for plain HTTP; otherwise the server owns it (SSL_CTX_free). `lasting`:
  /// whether a request (its head: request line and headers) holds its thread for long, like an
  /// event stream; such requests get a thread of their own.
  FrontServer(FrontLimits limits, SSL_CTX* tls, ConnectionPoller::Lasting lasting);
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
  class AcceptTasks;
  bool process_and_close_socket(socket_t sock) override;
  void refuse(socket_t sock);
  /// One request on `stream`; whether the connection may carry another.
  bool serve_request(ConnectionStream& stream, bool last);
  /// The requests whose heads are buffered on a polled connection.
  bool serve_polled(PolledConnection& c);
  /// A TLS connection, on its own thread for its whole life.
  bool serve_tls(socket_t sock);
  /// The 408 answer of a head that did not arrive within header_timeout.
  [[nodiscard]] std::string timeout_answer() const;

  FrontLimits limits_;
  SSL_CTX* tls_;
  int wake_fd_ = -1;  // eventfd, readable once wake_all() ran
  std::atomic<std::size_t> open_{0};
  std::atomic<std::uint64_t> accepted_{0};
  std::atomic<std::uint64_t> refused_{0};
  std::atomic<std::uint64_t> header_timeouts_{0};
  std::unique_ptr<ConnectionPoller> poller_;  ///< plain connections (none with TLS)
};

/// An SSL_CTX for a server certificate (chain) and private key in PEM files, TLS 1.2 at least.
/// Throws std::invalid_argument naming the file and OpenSSL's reason.
[[nodiscard]] SSL_CTX* make_tls_context(const std::string& cert_file, const std::string& key_file);

}  // namespace ehatune::server::detail
