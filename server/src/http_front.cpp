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

using SteadyClock = std::chrono::steady_clock;
using std::chrono::milliseconds;

int to_poll_ms(SteadyClock::duration d) {
  const auto ms = std::chrono::duration_cast<milliseconds>(d).count();
  return static_cast<int>(std::clamp<long long>(ms, 0, 24LL * 3600 * 1000));
}

void set_socket_timeouts(int fd, milliseconds t) {
  timeval tv{};
  tv.tv_sec = static_cast<time_t>(t.count() / 1000);
  tv.tv_usec = static_cast<suseconds_t>((t.count() % 1000) * 1000);
  setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  setsockopt(fd, SOL_SOCKET, SO_SNDTIMEO, &tv, sizeof tv);
}

void address_of(int fd, bool peer, std::string& ip, int& port) {
  sockaddr_storage addr{};
  socklen_t len = sizeof addr;
  const int rc = peer ? getpeername(fd, reinterpret_cast<sockaddr*>(&addr), &len)
                      : getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len);
  if (rc != 0) return;
  std::array<char, INET6_ADDRSTRLEN> text{};
  if (addr.ss_family == AF_INET) {
    const auto* a = reinterpret_cast<const sockaddr_in*>(&addr);
    inet_ntop(AF_INET, &a->sin_addr, text.data(), text.size());
    port = ntohs(a->sin_port);
  } else if (addr.ss_family == AF_INET6) {
    const auto* a = reinterpret_cast<const sockaddr_in6*>(&addr);
    inet_ntop(AF_INET6, &a->sin6_addr, text.data(), text.size());
    port = ntohs(a->sin6_port);
  }
  ip = text.data();
}

/// One connection, plain or TLS, with a read buffer (cpp-httplib reads request lines a byte at
/// a time). Reads wait in poll() on the socket and on the server's wake-up descriptor, only
/// when a read finds nothing there yet. An answer's header block is held back and sent with
/// the first body bytes (one segment per small answer instead of two); anything held is sent
/// before the next read, when an event stream asks whether the peer still reads, and at the end
/// of each request. The peer's and the local address are looked up once per connection.
class ConnectionStream final : public httplib::Stream {
 public:
  ConnectionStream(int fd, SSL* ssl, int wake_fd, milliseconds io_timeout)
      : fd_(fd), ssl_(ssl), wake_fd_(wake_fd), io_timeout_(io_timeout) {
    address_of(fd_, true, remote_ip_, remote_port_);
    address_of(fd_, false, local_ip_, local_port_);
  }

  bool is_readable() const override { return buffered() || wait_readable(io_timeout_); }

  /// The peer still reads: writable within io_timeout and not hung up (an event stream asks
  /// this between events to notice a follower that left).
  bool is_writable() const override {
    if (!const_cast<ConnectionStream*>(this)->flush()) return false;
    pollfd p{fd_, POLLOUT, 0};
    if (::poll(&p, 1, to_poll_ms(io_timeout_)) <= 0) return false;
    if ((p.revents & (POLLERR | POLLHUP)) != 0) return false;
    char byte = 0;
    const ssize_t n = ::recv(fd_, &byte, 1, MSG_PEEK | MSG_DONTWAIT);
    return !(n == 0 || (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR));
  }

  ssize_t read(char* ptr, size_t size) override {
    if (off_ < len_) {
      const std::size_t n = std::min(size, len_ - off_);
      std::copy_n(buffer_.data() + off_, n, ptr);
      off_ += n;
      return static_cast<ssize_t>(n);
    }
    if (!flush()) return -1;  // e.g. a 100 Continue the peer waits for before it sends
    ssize_t n = 0;
    if (ssl_) {
      if (!buffered() && !wait_readable(io_timeout_)) return -1;
      n = SSL_read(ssl_, buffer_.data(), static_cast<int>(buffer_.size()));
    } else {
      // What is there already needs no poll() (a keep-alive request that just arrived).
      n = ::recv(fd_, buffer_.data(), buffer_.size(), MSG_DONTWAIT);
      if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR)) {
        if (!wait_readable(io_timeout_)) return -1;
        n = ::recv(fd_, buffer_.data(), buffer_.size(), 0);
      }
    }
    if (n <= 0) return -1;
    got_bytes_ = true;
    off_ = 0;
    len_ = static_cast<std::size_t>(n);
    return read(ptr, size);
  }

  ssize_t write(const char* ptr, size_t size) override {
    // Headers that came too slowly are answered 408 (answer_timeout), not with cpp-httplib's 400.
    if (timed_out_) return -1;
    const std::string_view data(ptr, size);
    if (held_.empty() && size <= kHoldLimit && data.ends_with("\r\n\r\n")) {
      held_.assign(data);  // a header block: sent with what follows
      wrote_ = true;
      return static_cast<ssize_t>(size);
    }
    if (!held_.empty()) {
      held_.append(data);
      const bool ok = flush();
      return ok ? static_cast<ssize_t>(size) : -1;
    }
    return write_all(ptr, size);
  }

  /// Sends what write() held back; false when the connection cannot take it.
  bool flush() {
    if (held_.empty()) return true;
    const ssize_t n = write_all(held_.data(), held_.size());
    held_.clear();
    return n >= 0;
  }

  /// The 408 answer of a request whose headers did not arrive in time.
  void answer_timeout(const std::string& answer) { write_all(answer.data(), answer.size()); }

  /// Sends all of it, waiting (poll, up to io_timeout at a time) only while the socket's send
  /// buffer is full.
  ssize_t write_all(const char* ptr, size_t size) {
    std::size_t sent = 0;
    bool wait = ssl_ != nullptr;  // a plain socket tries first, and polls only when it is full
    while (sent < size) {
      if (wait) {
        pollfd p{fd_, POLLOUT, 0};
        if (::poll(&p, 1, to_poll_ms(io_timeout_)) <= 0 || (p.revents & (POLLERR | POLLHUP))) {
          return -1;
        }
      }
      ssize_t n = 0;
      if (ssl_) {
        n = SSL_write(ssl_, ptr + sent,
                      static_cast<int>(std::min<std::size_t>(size - sent, 1 << 20)));
      } else {
        n = ::send(fd_, ptr + sent, size - sent, MSG_NOSIGNAL | MSG_DONTWAIT);
        if (n < 0 && (errno == EINTR || errno == EAGAIN || errno == EWOULDBLOCK)) {
          wait = true;
          continue;
        }
      }
      if (n <= 0) return -1;
      sent += static_cast<std::size_t>(n);
      wrote_ = true;
    }
    return static_cast<ssize_t>(size);
  }

  void get_remote_ip_and_port(std::string& ip, int& port) const override {
    ip = remote_ip_;
    port = remote_port_;
  }
  void get_local_ip_and_port(std::string& ip, int& port) const override {
    ip = local_ip_;
    port = local_port_;
  }
  socket_t socket() const override { return fd_; }

  /// Waits up to `idle` for the next request's first byte; false on idle timeout, hang-up or
  /// wake-up.
  bool wait_for_request(milliseconds idle) {
    if (buffered()) return true;
    return wait_readable(idle);
  }

  /// A request starts: its line and headers must be in by `deadline`.
  void begin_request(SteadyClock::time_point deadline) {
    deadline_ = deadline;
    timed_out_ = false;
    parsed_ = false;
    got_bytes_ = buffered();
    wrote_ = false;
  }
  /// The headers are in: body reads are limited by io_timeout only.
  void end_headers() {
    deadline_.reset();
    parsed_ = true;
  }
  /// The request line and headers parsed (else cpp-httplib answered 400 or 414, and what follows
  /// on the connection cannot be trusted to start a request).
  [[nodiscard]] bool parsed() const { return parsed_; }

  [[nodiscard]] bool header_timed_out() const { return timed_out_; }
  [[nodiscard]] bool wrote() const { return wrote_; }
  [[nodiscard]] bool got_bytes() const { return got_bytes_; }

 private:
  [[nodiscard]] bool buffered() const {
    return off_ < len_ || (ssl_ != nullptr && SSL_pending(ssl_) > 0);
  }

  /// Readable within `limit` (and before the header deadline); false on wake-up or hang-up
  /// without data.
  bool wait_readable(milliseconds limit) const {
    auto until = SteadyClock::now() + limit;
    const bool capped = deadline_ && *deadline_ < until;
    if (capped) until = *deadline_;
    for (;;) {
      std::array<pollfd, 2> p{pollfd{fd_, POLLIN, 0}, pollfd{wake_fd_, POLLIN, 0}};
      const int n = ::poll(p.data(), p.size(), to_poll_ms(until - SteadyClock::now()));
      if (n < 0 && errno == EINTR) continue;
      if (n < 0) return false;
      if (n == 0) {
        if (capped) timed_out_ = true;
        return false;
      }
      if ((p[1].revents & POLLIN) != 0) return false;  // the service stops
      return (p[0].revents & (POLLIN | POLLHUP | POLLERR)) != 0;
    }
  }

  /// A header block longer than this is sent at once.
  static constexpr std::size_t kHoldLimit = 8192;

  int fd_;
  SSL* ssl_;
  int wake_fd_;
  milliseconds io_timeout_;
  std::string remote_ip_, local_ip_;
  int remote_port_ = 0, local_port_ = 0;
  std::string held_;  ///< a header block write() has not sent yet
  // Not zeroed: only what a read wrote is used, and pages no read touched cost no memory.
  std::array<char, 16384> buffer_;
  std::size_t off_ = 0;
  std::size_t len_ = 0;
  std::optional<SteadyClock::time_point> deadline_;
  mutable bool timed_out_ = false;
  bool wrote_ = false;
  bool got_bytes_ = false;
  bool parsed_ = false;
};

void send_all(int fd, const std::string& text) {
  std::size_t sent = 0;
  while (sent < text.size()) {
    const ssize_t n = ::send(fd, text.data() + sent, text.size() - sent, MSG_NOSIGNAL);
    if (n <= 0) return;
    sent += static_cast<std::size_t>(n);
  }
}

std::string plain_answer(int status, const char* reason, const std::string& code,
                         const std::string& message, const std::string& extra_headers) {
  const std::string body = error_body(code, message, "").dump();
  return "HTTP/1.1 " + std::to_string(status) + " " + reason +
         "\r\nContent-Type: application/json\r\nContent-Length: " + std::to_string(body.size()) +
         "\r\n" + extra_headers + "Connection: close\r\n\r\n" + body;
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
// ConnectionThreads

ConnectionThreads::ConnectionThreads(std::size_t warm, std::size_t max_threads)
    : warm_(warm), max_threads_(std::max<std::size_t>(max_threads, 1)) {}

ConnectionThreads::~ConnectionThreads() {
  shutdown();
}

void ConnectionThreads::enqueue(std::function<void()> fn) {
  const std::lock_guard lock(mutex_);
  reap();
  jobs_.push_back(std::move(fn));
  if (idle_ < jobs_.size() && threads_.size() < max_threads_) {
    threads_.emplace_back([this] { work(); });
  }
  ready_.notify_one();
}

void ConnectionThreads::shutdown() {
  std::list<std::thread> threads;
  {
    const std::lock_guard lock(mutex_);
    stop_ = true;
    reap();
    threads.swap(threads_);
  }
  ready_.notify_all();
  for (std::thread& t : threads) t.join();
}

void ConnectionThreads::reap() {
  for (std::thread& t : ended_) t.join();
  ended_.clear();
}

void ConnectionThreads::work() {
  std::unique_lock lock(mutex_);
  for (;;) {
    ++idle_;
    const bool woken =
        ready_.wait_for(lock, std::chrono::seconds(30), [&] { return stop_ || !jobs_.empty(); });
    --idle_;
    if (jobs_.empty()) {
      if (stop_) return;
      if (!woken && threads_.size() > warm_) {
        // Idle for long: this thread ends (joined by the next enqueue or the shutdown).
        const auto self = std::find_if(threads_.begin(), threads_.end(), [](const std::thread& t) {
          return t.get_id() == std::this_thread::get_id();
        });
        if (self != threads_.end()) {
          ended_.splice(ended_.end(), threads_, self);
          return;
        }
      }
      continue;
    }
    std::function<void()> fn = std::move(jobs_.front());
    jobs_.pop_front();
    lock.unlock();
    fn();
    fn = nullptr;
    lock.lock();
  }
}

// ---------------------------------------------------------------------------------------------
// FrontServer

FrontServer::FrontServer(FrontLimits limits, SSL_CTX* tls) : limits_(limits), tls_(tls) {
  wake_fd_ = ::eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK);
  if (wake_fd_ < 0) throw std::runtime_error("cannot create an eventfd for the HTTP front");
  const std::size_t warm = limits_.warm_threads;
  // Beyond the cap, the few threads that answer 503 and close.
  const std::size_t max_threads = limits_.max_connections + 64;
  new_task_queue = [warm, max_threads] { return new ConnectionThreads(warm, max_threads); };
  set_tcp_nodelay(true);
}

FrontServer::~FrontServer() {
  if (tls_) SSL_CTX_free(tls_);
  ::close(wake_fd_);
}

void FrontServer::widen_backlog(int backlog) {
  const socket_t s = svr_sock_;
  if (s != INVALID_SOCKET) ::listen(s, backlog);
}

void FrontServer::wake_all() {
  const std::uint64_t one = 1;
  [[maybe_unused]] const ssize_t n = ::write(wake_fd_, &one, sizeof one);
}

FrontStats FrontServer::stats() const {
  return FrontStats{open_.load(), accepted_.load(), refused_.load(), header_timeouts_.load()};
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
  struct Count {
    std::atomic<std::size_t>& n;
    ~Count() { --n; }
  };
  const std::size_t open = ++open_;
  const Count count{open_};
  if (open > limits_.max_connections) {
    refuse(sock);
    return false;
  }
  ++accepted_;
  const int yes = 1;
  setsockopt(sock, IPPROTO_TCP, TCP_NODELAY, &yes, sizeof yes);

  SSL* ssl = nullptr;
  if (tls_) {
    ssl = SSL_new(tls_);
    // The handshake is part of what must arrive within the header limit.
    set_socket_timeouts(sock, limits_.header_timeout);
    if (ssl == nullptr || SSL_set_fd(ssl, sock) != 1 || SSL_accept(ssl) != 1) {
      if (ssl) SSL_free(ssl);
      ERR_clear_error();
      ::close(sock);
      return false;
    }
    set_socket_timeouts(sock, limits_.io_timeout);
  }

  bool ok = true;
  {
    ConnectionStream stream(sock, ssl, wake_fd_, limits_.io_timeout);
    for (std::size_t left = std::max<std::size_t>(keep_alive_max_count_, 1);
         left > 0 && svr_sock_ != INVALID_SOCKET; --left) {
      if (!stream.wait_for_request(limits_.keep_alive_timeout)) break;
      stream.begin_request(SteadyClock::now() + limits_.header_timeout);
      bool closed = false;
      ok = process_request(stream, left == 1, closed,
                           [&stream](httplib::Request&) { stream.end_headers(); });
      if (!stream.flush()) ok = false;
      if (stream.header_timed_out()) {
        ++header_timeouts_;
        if (stream.got_bytes()) {
          const std::string answer = plain_answer(
              408, "Request Timeout", "request_timeout",
              "the request line and headers did not arrive within " +
                  std::to_string(limits_.header_timeout.count()) + " ms (header-timeout)",
              "");
          stream.answer_timeout(answer);
        }
        break;
      }
      if (!ok || closed || !stream.parsed()) break;
    }
  }
  if (ssl) {
    SSL_shutdown(ssl);
    SSL_free(ssl);
    ERR_clear_error();
  }
  ::shutdown(sock, SHUT_RDWR);
  ::close(sock);
  return ok;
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
