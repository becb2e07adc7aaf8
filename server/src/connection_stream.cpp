#include "connection_stream.hpp"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/uio.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

#include "api_error.hpp"

namespace ehatune::server::detail {

namespace {

using std::chrono::milliseconds;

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

}  // namespace

int to_poll_ms(SteadyClock::duration d) {
  const auto ms = std::chrono::duration_cast<milliseconds>(d).count();
  return static_cast<int>(std::clamp<long long>(ms, 0, 24LL * 3600 * 1000));
}

ConnectionStream::ConnectionStream(int fd, SSL* ssl, int wake_fd, milliseconds io_timeout)
    : fd_(fd), ssl_(ssl), wake_fd_(wake_fd), io_timeout_(io_timeout) {
  address_of(fd_, true, remote_ip_, remote_port_);
  address_of(fd_, false, local_ip_, local_port_);
}

bool ConnectionStream::is_readable() const {
  return buffered() || wait_readable(io_timeout_);
}

bool ConnectionStream::is_writable() const {
  if (!const_cast<ConnectionStream*>(this)->flush()) return false;
  pollfd p{fd_, POLLOUT, 0};
  if (::poll(&p, 1, to_poll_ms(io_timeout_)) <= 0) return false;
  if ((p.revents & (POLLERR | POLLHUP)) != 0) return false;
  char byte = 0;
  const ssize_t n = ::recv(fd_, &byte, 1, MSG_PEEK | MSG_DONTWAIT);
  return !(n == 0 || (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR));
}

ssize_t ConnectionStream::read(char* ptr, size_t size) {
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

ssize_t ConnectionStream::write(const char* ptr, size_t size) {
  // Headers that came too slowly are answered 408 (answer_timeout), not with cpp-httplib's 400.
  if (timed_out_) return -1;
  const std::string_view data(ptr, size);
  if (held_.empty() && size <= kHoldLimit && data.ends_with("\r\n\r\n")) {
    held_.assign(data);  // a header block: sent with what follows
    wrote_ = true;
    return static_cast<ssize_t>(size);
  }
  if (!held_.empty()) {
    bool ok = false;
    if (ssl_ == nullptr && size > kHoldLimit) {
      ok = write_both(held_, data);  // a large body is not copied behind its header block
      held_.clear();
    } else {
      held_.append(data);
      ok = flush();
    }
    return ok ? static_cast<ssize_t>(size) : -1;
  }
  return write_all(ptr, size);
}

bool ConnectionStream::write_both(std::string_view first, std::string_view second) {
  std::array<iovec, 2> parts{iovec{const_cast<char*>(first.data()), first.size()},
                             iovec{const_cast<char*>(second.data()), second.size()}};
  std::size_t at = 0;  // the first part not sent whole
  while (at < parts.size()) {
    msghdr message{};
    message.msg_iov = parts.data() + at;
    message.msg_iovlen = parts.size() - at;
    const ssize_t n = ::sendmsg(fd_, &message, MSG_NOSIGNAL | MSG_DONTWAIT);
    if (n < 0 && (errno == EINTR || errno == EAGAIN || errno == EWOULDBLOCK)) {
      pollfd p{fd_, POLLOUT, 0};
      if (::poll(&p, 1, to_poll_ms(io_timeout_)) <= 0 || (p.revents & (POLLERR | POLLHUP))) {
        return false;
      }
      continue;
    }
    if (n <= 0) return false;
    wrote_ = true;
    auto sent = static_cast<std::size_t>(n);
    while (at < parts.size() && sent >= parts[at].iov_len) sent -= parts[at++].iov_len;
    if (at < parts.size()) {
      parts[at].iov_base = static_cast<char*>(parts[at].iov_base) + sent;
      parts[at].iov_len -= sent;
    }
  }
  return true;
}

bool ConnectionStream::flush() {
  if (held_.empty()) return true;
  const ssize_t n = write_all(held_.data(), held_.size());
  held_.clear();
  return n >= 0;
}

void ConnectionStream::answer_timeout(const std::string& answer) {
  write_all(answer.data(), answer.size());
}

ssize_t ConnectionStream::write_all(const char* ptr, size_t size) {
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

void ConnectionStream::get_remote_ip_and_port(std::string& ip, int& port) const {
  ip = remote_ip_;
  port = remote_port_;
}

void ConnectionStream::get_local_ip_and_port(std::string& ip, int& port) const {
  ip = local_ip_;
  port = local_port_;
}

bool ConnectionStream::wait_for_request(milliseconds idle) {
  if (buffered()) return true;
  return wait_readable(idle);
}

ConnectionStream::Fill ConnectionStream::fill() {
  if (off_ == len_) {
    off_ = 0;
    len_ = 0;
  } else if (len_ == buffer_.size() && off_ > 0) {
    // The rest moves to the front: room for the head it starts.
    std::memmove(buffer_.data(), buffer_.data() + off_, len_ - off_);
    len_ -= off_;
    off_ = 0;
  }
  if (len_ == buffer_.size()) return Fill::nothing;
  const ssize_t n = ::recv(fd_, buffer_.data() + len_, buffer_.size() - len_, MSG_DONTWAIT);
  if (n > 0) {
    len_ += static_cast<std::size_t>(n);
    return Fill::data;
  }
  if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR)) return Fill::nothing;
  return Fill::closed;
}

std::size_t ConnectionStream::head_end() const {
  const std::string_view data(buffer_.data() + off_, len_ - off_);
  const std::size_t crlf = data.find("\r\n\r\n");
  const std::size_t lf = data.find("\n\n");
  const std::size_t end = std::min(crlf == std::string_view::npos ? crlf : crlf + 4,
                                   lf == std::string_view::npos ? lf : lf + 2);
  return end == std::string_view::npos ? end : off_ + end;
}

bool ConnectionStream::head_ready() const {
  return head_end() != std::string_view::npos || (off_ == 0 && len_ == buffer_.size());
}

std::string_view ConnectionStream::head() const {
  const std::size_t end = head_end();
  if (end == std::string_view::npos) return {};
  return {buffer_.data() + off_, end - off_};
}

std::size_t ConnectionStream::buffered_after_head() const {
  const std::size_t end = head_end();
  return end == std::string_view::npos ? 0 : len_ - end;
}

void ConnectionStream::begin_request(SteadyClock::time_point deadline) {
  deadline_ = deadline;
  timed_out_ = false;
  parsed_ = false;
  got_bytes_ = buffered();
  wrote_ = false;
}

void ConnectionStream::end_headers() {
  deadline_.reset();
  parsed_ = true;
}

bool ConnectionStream::buffered() const {
  return off_ < len_ || (ssl_ != nullptr && SSL_pending(ssl_) > 0);
}

bool ConnectionStream::wait_readable(milliseconds limit) const {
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

std::string plain_answer(int status, const char* reason, const std::string& code,
                         const std::string& message, const std::string& extra_headers) {
  const std::string body = error_body(code, message, "").dump();
  return "HTTP/1.1 " + std::to_string(status) + " " + reason +
         "\r\nContent-Type: application/json\r\nContent-Length: " + std::to_string(body.size()) +
         "\r\n" + extra_headers + "Connection: close\r\n\r\n" + body;
}

}  // namespace ehatune::server::detail
