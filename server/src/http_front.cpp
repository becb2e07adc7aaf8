#include "http_front.hpp"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <openssl/err.h>
#include <poll.h>
#include <sys/eventfd.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>

#include "api_error.hpp"

namespace ehatune::server::detail {

namespace {

using std::chrono::milliseconds;

void set_socket_timeouts(int fd, milliseconds t) {
  timeval tv{};
  tv.tv_sec = static_cast<time_t>(t.count() / 1000);
  tv.tv_usec = static_cast<suseconds_t>((t.count() % 1000) * 1000);
  setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  setsockopt(fd, SOL_SOCKET, SO_SNDTIMEO, &tv, sizeof tv);
}

void send_all(int fd, const std::string& text) {
  std::size_t sent = 0;
  while (sent < text.size()) {
    const ssize_t n = ::send(fd, text.data() + sent, text.size() - sent, MSG_NOSIGNAL);
    if (n <= 0) return;
    sent += static_cast<std::size_t>(n);
  }
}

/// Reads and drops what the peer sends for up to `limit` (until it closes), so that closing
/// does not reset the connection before the peer has read our answer.
void drain(int fd, milliseconds limit) {
  const auto until = SteadyClock::now() + limit;
  std::array<char, 4096> sink{};
  for (;;) {
    pollfd p{fd, POLLIN, 0};
    if (::poll(&p, 1, to_poll_ms(until - SteadyClock::now())) <= 0) return;
    if (::recv(fd, sink.data(), sink.size(), MSG_DONTWAIT) <= 0) return;
  }
}

std::string openssl_error() {
  const unsigned long e = ERR_get_error();
  if (e == 0) return "unknown error";
  std::array<char, 256> text{};
  ERR_error_string_n(e, text.data(), text.size());
  return text.data();
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// FrontServer

/// cpp-httplib's task queue of accepted connections: a thread each for the moment it takes to
/// hand a plain one to the poller (or for the whole life of a TLS one). Its shutdown, at the end
/// of listen(), waits for the answers in flight on polled connections too.
class FrontServer::AcceptTasks final : public httplib::TaskQueue {
 public:
  AcceptTasks(FrontServer& front, std::size_t warm, std::size_t max_threads)
      : front_(front), threads_(warm, max_threads) {}
  void enqueue(std::function<void()> fn) override { threads_.enqueue(std::move(fn)); }
  void shutdown() override {
    threads_.shutdown();  // accepted connections handed over (and TLS ones served) first
    if (front_.poller_) front_.poller_->stop();
  }

 private:
  FrontServer& front_;
  ConnectionThreads threads_;
};

FrontServer::FrontServer(FrontLimits limits, SSL_CTX* tls, ConnectionPoller::Lasting lasting)
    : limits_(limits), tls_(tls) {
  wake_fd_ = ::eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK);
  if (wake_fd_ < 0) throw std::runtime_error("cannot create an eventfd for the HTTP front");
  const std::size_t warm = limits_.warm_threads;
  // Beyond the cap, the few threads that answer 503 and close.
  const std::size_t max_threads = limits_.max_connections + 64;
  new_task_queue = [this, warm, max_threads] { return new AcceptTasks(*this, warm, max_threads); };
  set_tcp_nodelay(true);
  if (!tls_) {
    PollerSettings p;
    p.workers = limits_.workers;
    p.keep_alive_timeout = limits_.keep_alive_timeout;
    p.header_timeout = limits_.header_timeout;
    p.io_timeout = limits_.io_timeout;
    p.warm_threads = warm;
    p.max_threads = max_threads;
    p.header_timeout_answer = timeout_answer();
    poller_ = std::make_unique<ConnectionPoller>(
        std::move(p), wake_fd_, [this](PolledConnection& c) { return serve_polled(c); },
        std::move(lasting), [this] { --open_; });
  }
}

FrontServer::~FrontServer() {
  if (poller_) poller_->stop();
  if (tls_) SSL_CTX_free(tls_);
  ::close(wake_fd_);
}

void FrontServer::widen_backlog(int backlog) {
  const socket_t s = svr_sock_;
  if (s != INVALID_SOCKET) ::listen(s, backlog);
}

void FrontServer::wake_all() {
  if (poller_) poller_->begin_stop();
  const std::uint64_t one = 1;
  [[maybe_unused]] const ssize_t n = ::write(wake_fd_, &one, sizeof one);
}

FrontStats FrontServer::stats() const {
  FrontStats s{open_.load(), accepted_.load(), refused_.load(), header_timeouts_.load()};
  if (poller_) {
    const PollerStats p = poller_->stats();
    s.header_timeouts += p.header_timeouts;
    s.own_thread_requests = p.own_thread_requests;
    s.stalled_requests = p.stalled_requests;
  }
  return s;
}

std::string FrontServer::timeout_answer() const {
  return plain_answer(408, "Request Timeout", "request_timeout",
                      "the request line and headers did not arrive within " +
                          std::to_string(limits_.header_timeout.count()) + " ms (header-timeout)",
                      "");
}

void FrontServer::refuse(socket_t sock) {
  ++refused_;
  if (!tls_) {
    // Whatever request line already came is dropped; the answer says why and when to retry.
    drain(sock, milliseconds(20));
    send_all(sock,
             plain_answer(503, "Service Unavailable", "too_many_connections",
                          "the service has " + std::to_string(limits_.max_connections) +
                              " connections open, its limit (max-connections); retry later",
                          "Retry-After: " + std::to_string(limits_.retry_after_seconds) + "\r\n"));
    ::shutdown(sock, SHUT_WR);
    drain(sock, milliseconds(200));
  }
  ::close(sock);
}

bool FrontServer::process_and_close_socket(socket_t sock) {
  if (++open_ > limits_.max_connections) {
    refuse(sock);
    --open_;
    return false;
  }
  ++accepted_;
  const int yes = 1;
  setsockopt(sock, IPPROTO_TCP, TCP_NODELAY, &yes, sizeof yes);
  if (poller_) {
    poller_->adopt(sock, keep_alive_max_count_);  // --open_ once it closes
    return true;
  }
  const bool ok = serve_tls(sock);
  --open_;
  return ok;
}

bool FrontServer::serve_request(ConnectionStream& stream, bool last) {
  stream.begin_request(SteadyClock::now() + limits_.header_timeout);
  bool closed = false;
  bool ok =
      process_request(stream, last, closed, [&stream](httplib::Request&) { stream.end_headers(); });
  if (!stream.flush()) ok = false;
  if (stream.header_timed_out()) {
    ++header_timeouts_;
    if (stream.got_bytes()) stream.answer_timeout(timeout_answer());
    return false;
  }
  return ok && !closed && stream.parsed() && svr_sock_ != INVALID_SOCKET;
}

bool FrontServer::serve_polled(PolledConnection& c) {
  do {
    const bool last = c.requests_left <= 1;
    --c.requests_left;
    if (!serve_request(c.stream, last) || last) return false;
  } while (c.stream.head_ready());
  return true;
}

bool FrontServer::serve_tls(socket_t sock) {
  SSL* ssl = SSL_new(tls_);
  // The handshake is part of what must arrive within the header limit.
  set_socket_timeouts(sock, limits_.header_timeout);
  if (ssl == nullptr || SSL_set_fd(ssl, sock) != 1 || SSL_accept(ssl) != 1) {
    if (ssl) SSL_free(ssl);
    ERR_clear_error();
    ::close(sock);
    return false;
  }
  set_socket_timeouts(sock, limits_.io_timeout);
  {
    ConnectionStream stream(sock, ssl, wake_fd_, limits_.io_timeout);
    for (std::size_t left = std::max<std::size_t>(keep_alive_max_count_, 1);
         left > 0 && svr_sock_ != INVALID_SOCKET; --left) {
      if (!stream.wait_for_request(limits_.keep_alive_timeout)) break;
      if (!serve_request(stream, left == 1)) break;
    }
  }
  SSL_shutdown(ssl);
  SSL_free(ssl);
  ERR_clear_error();
  ::shutdown(sock, SHUT_RDWR);
  ::close(sock);
  return true;
}

SSL_CTX* make_tls_context(const std::string& cert_file, const std::string& key_file) {
  SSL_CTX* ctx = SSL_CTX_new(TLS_server_method());
  if (ctx == nullptr) throw std::runtime_error("TLS: cannot create a context: " + openssl_error());
  SSL_CTX_set_min_proto_version(ctx, TLS1_2_VERSION);
  SSL_CTX_set_mode(ctx, SSL_MODE_AUTO_RETRY);
  if (SSL_CTX_use_certificate_chain_file(ctx, cert_file.c_str()) != 1) {
    const std::string why = openssl_error();
    SSL_CTX_free(ctx);
    throw std::invalid_argument("tls-cert " + cert_file +
                                ": cannot read a PEM certificate (chain): " + why);
  }
  if (SSL_CTX_use_PrivateKey_file(ctx, key_file.c_str(), SSL_FILETYPE_PEM) != 1) {
    const std::string why = openssl_error();
    SSL_CTX_free(ctx);
    throw std::invalid_argument("tls-key " + key_file + ": cannot read a PEM private key: " + why);
  }
  if (SSL_CTX_check_private_key(ctx) != 1) {
    const std::string why = openssl_error();
    SSL_CTX_free(ctx);
    throw std::invalid_argument("tls-key " + key_file + " does not match the certificate " +
                                cert_file + ": " + why);
  }
  return ctx;
}

}  // namespace ehatune::server::detail
