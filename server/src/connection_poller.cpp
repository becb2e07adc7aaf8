#include "connection_poller.hpp"

#include <poll.h>
#include <sys/epoll.h>
#include <sys/eventfd.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <optional>
#include <stdexcept>

namespace ehatune::server::detail {

namespace {

using std::chrono::milliseconds;

/// How often the sweeper looks for workers stuck in one request.
constexpr milliseconds kStallCheck{20};
/// A stand-in worker leaves after waiting this long for a request.
constexpr int kStandInIdleMs = 200;

SteadyClock::rep ticks(SteadyClock::time_point t) {
  return t.time_since_epoch().count();
}

bool equals_ignoring_case(std::string_view a, std::string_view b) {
  return a.size() == b.size() && std::equal(a.begin(), a.end(), b.begin(), [](char x, char y) {
           return std::tolower(static_cast<unsigned char>(x)) ==
                  std::tolower(static_cast<unsigned char>(y));
         });
}

/// The value of header `name` in a request head (the first one), trimmed; nullopt when absent.
std::optional<std::string_view> header_value(std::string_view head, std::string_view name) {
  std::size_t line = head.find('\n');  // past the request line
  while (line != std::string_view::npos && line + 1 < head.size()) {
    const std::size_t start = line + 1;
    line = head.find('\n', start);
    std::string_view text =
        head.substr(start, line == std::string_view::npos ? line : line - start);
    if (!text.empty() && text.back() == '\r') text.remove_suffix(1);
    const std::size_t colon = text.find(':');
    if (colon == std::string_view::npos || !equals_ignoring_case(text.substr(0, colon), name)) {
      continue;
    }
    std::string_view value = text.substr(colon + 1);
    while (!value.empty() && (value.front() == ' ' || value.front() == '\t'))
      value.remove_prefix(1);
    while (!value.empty() && (value.back() == ' ' || value.back() == '\t')) value.remove_suffix(1);
    return value;
  }
  return std::nullopt;
}

}  // namespace

ConnectionPoller::ConnectionPoller(PollerSettings settings, int wake_fd, Serve serve,
                                   Lasting lasting, std::function<void()> closed)
    : settings_(std::move(settings)),
      wake_fd_(wake_fd),
      serve_(std::move(serve)),
      lasting_(std::move(lasting)),
      closed_(std::move(closed)),
      own_threads_(settings_.warm_threads, settings_.max_threads) {
  epoll_fd_ = ::epoll_create1(EPOLL_CLOEXEC);
  stop_fd_ = ::eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK);
  epoll_event ev{};
  ev.events = EPOLLIN;  // level-triggered: once raised, every worker's wait returns it
  ev.data.ptr = nullptr;
  if (epoll_fd_ < 0 || stop_fd_ < 0 || ::epoll_ctl(epoll_fd_, EPOLL_CTL_ADD, stop_fd_, &ev) != 0) {
    if (epoll_fd_ >= 0) ::close(epoll_fd_);
    if (stop_fd_ >= 0) ::close(stop_fd_);
    throw std::runtime_error("cannot create the HTTP front's epoll set or eventfd");
  }
  const std::size_t workers = std::max<std::size_t>(settings_.workers, 1);
  busy_since_ = std::make_unique<std::atomic<SteadyClock::rep>[]>(workers);
  workers_.reserve(workers);
  for (std::size_t i = 0; i < workers; ++i) {
    busy_since_[i].store(0);
    workers_.emplace_back([this, i] { work(i, false); });
  }
  sweeper_ = std::thread([this] { sweep_loop(); });
}

ConnectionPoller::~ConnectionPoller() {
  stop();
  ::close(epoll_fd_);
  ::close(stop_fd_);
}

void ConnectionPoller::adopt(int fd, std::size_t requests) {
  auto* c =
      new PolledConnection(fd, wake_fd_, settings_.io_timeout, std::max<std::size_t>(requests, 1));
  c->deadline.store(ticks(SteadyClock::now() + settings_.keep_alive_timeout));
  {
    const std::lock_guard lock(registry_mutex_);
    if (!stopping()) {
      // Armed before a stop can look: a stop from now on ends it as an idle connection.
      c->armed.store(true);
      registry_.insert(c);
    }
  }
  if (!c->armed.load()) {
    // Accepted as the service stopped: closed unanswered, as by a stopped listener.
    ::close(fd);
    delete c;
    if (closed_) closed_();
    return;
  }
  epoll_event ev{};
  ev.events = EPOLLIN | EPOLLRDHUP | EPOLLONESHOT;
  ev.data.ptr = c;
  if (::epoll_ctl(epoll_fd_, EPOLL_CTL_ADD, fd, &ev) != 0) {
    c->armed.store(false);
    retire(c);
  }
}

void ConnectionPoller::begin_stop() {
  const std::lock_guard lock(registry_mutex_);
  stopping_.store(true, std::memory_order_release);
  for (PolledConnection* c : registry_) {
    if (c->armed.load(std::memory_order_acquire) && !c->expired.exchange(true)) {
      ::shutdown(c->fd, SHUT_RD);  // wakes a worker, which closes it
    }
  }
}

void ConnectionPoller::stop() {
  std::call_once(stopped_, [this] {
    begin_stop();
    {
      const std::lock_guard lock(sweep_mutex_);
      sweep_quit_ = true;
    }
    sweep_wake_.notify_all();
    sweeper_.join();
    // Each worker ends at its next wait (after the answer it is giving).
    const std::uint64_t one = 1;
    [[maybe_unused]] const ssize_t n = ::write(stop_fd_, &one, sizeof one);
    for (std::thread& t : workers_) t.join();
    own_threads_.shutdown();  // event streams and uploads end; stand-ins see the stop too
    // Nobody owns a connection now: what is left waits in the epoll set.
    std::vector<PolledConnection*> left;
    {
      const std::lock_guard lock(registry_mutex_);
      left.assign(registry_.begin(), registry_.end());
    }
    for (PolledConnection* c : left) retire(c);
  });
}

PollerStats ConnectionPoller::stats() const {
  return PollerStats{header_timeouts_.load(), own_thread_.load(), stalled_.load()};
}

void ConnectionPoller::work(std::size_t slot, bool stand_in) {
  epoll_event ev{};
  for (;;) {
    if (!stand_in) busy_since_[slot].store(0, std::memory_order_relaxed);
    const int n = ::epoll_wait(epoll_fd_, &ev, 1, stand_in ? kStandInIdleMs : -1);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return;                  // a stand-in's idle spell ended (or the set failed)
    if (ev.data.ptr == nullptr) return;  // the stop
    if (stand_in) {
      ++stalled_;
    } else {
      busy_since_[slot].store(ticks(SteadyClock::now()), std::memory_order_relaxed);
    }
    readable(static_cast<PolledConnection*>(ev.data.ptr));
  }
}

void ConnectionPoller::readable(PolledConnection* c) {
  c->armed.store(false, std::memory_order_release);
  if (c->expired.load(std::memory_order_acquire)) {
    if (c->reading_head && !stopping()) {
      ++header_timeouts_;
      const std::string& answer = settings_.header_timeout_answer;
      [[maybe_unused]] const ssize_t n =
          ::send(c->fd, answer.data(), answer.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
    }
    retire(c);
    return;
  }
  if (c->stream.fill() == ConnectionStream::Fill::closed) {
    retire(c);
    return;
  }
  if (c->stream.head_ready()) {
    dispatch(c);
    return;
  }
  SteadyClock::time_point deadline{SteadyClock::duration(c->deadline.load())};
  if (!c->reading_head && c->stream.buffered_bytes() > 0) {
    // A request's first bytes: its head must be in within header_timeout of them.
    c->reading_head = true;
    deadline = SteadyClock::now() + settings_.header_timeout;
  }
  rearm(c, deadline);
}

bool ConnectionPoller::needs_own_thread(const PolledConnection& c) const {
  const std::string_view head = c.stream.head();
  if (head.empty()) return false;  // a head too long: cpp-httplib answers it at once
  if (lasting_ && lasting_(head)) return true;
  if (header_value(head, "Transfer-Encoding") || header_value(head, "Expect")) return true;
  if (const auto length = header_value(head, "Content-Length")) {
    std::size_t n = 0;
    const auto [end, ec] = std::from_chars(length->data(), length->data() + length->size(), n);
    // A body not all in yet is read on a thread of its own (cpp-httplib answers a bad length).
    if (ec == std::errc() && end == length->data() + length->size()) {
      return n > c.stream.buffered_after_head();
    }
  }
  return false;
}

void ConnectionPoller::dispatch(PolledConnection* c) {
  if (needs_own_thread(*c)) {
    ++own_thread_;
    own_threads_.enqueue([this, c] { serve(c); });
    return;
  }
  serve(c);
}

void ConnectionPoller::serve(PolledConnection* c) {
  for (;;) {
    bool keep = false;
    try {
      keep = serve_(*c);
    } catch (...) {
      keep = false;  // the front's own failure: this connection ends, the service goes on
    }
    if (!keep || stopping()) {
      retire(c);
      return;
    }
    if (!c->stream.head_ready()) break;
    // Pipelined: the next head is in already.
    if (needs_own_thread(*c)) {
      dispatch(c);
      return;
    }
  }
  c->reading_head = c->stream.buffered_bytes() > 0;
  rearm(c, SteadyClock::now() +
               (c->reading_head ? settings_.header_timeout : settings_.keep_alive_timeout));
}

void ConnectionPoller::rearm(PolledConnection* c, SteadyClock::time_point deadline) {
  c->deadline.store(ticks(deadline), std::memory_order_relaxed);
  c->armed.store(true, std::memory_order_release);
  epoll_event ev{};
  ev.events = EPOLLIN | EPOLLRDHUP | EPOLLONESHOT;
  ev.data.ptr = c;
  // After this call another worker may own it: nothing here touches it afterwards.
  if (::epoll_ctl(epoll_fd_, EPOLL_CTL_MOD, c->fd, &ev) != 0) {
    c->armed.store(false);
    retire(c);
  }
}

void ConnectionPoller::retire(PolledConnection* c) {
  {
    const std::lock_guard lock(registry_mutex_);
    registry_.erase(c);
  }
  ::shutdown(c->fd, SHUT_RDWR);
  ::close(c->fd);  // leaves the epoll set with it
  delete c;
  if (closed_) closed_();
}

void ConnectionPoller::sweep_loop() {
  const milliseconds shortest = std::min(settings_.header_timeout, settings_.keep_alive_timeout);
  const milliseconds scan_every = std::clamp(shortest / 10, milliseconds(5), milliseconds(250));
  auto next_scan = SteadyClock::now() + scan_every;
  std::unique_lock lock(sweep_mutex_);
  for (;;) {
    sweep_wake_.wait_for(lock, std::min(kStallCheck, scan_every), [&] { return sweep_quit_; });
    if (sweep_quit_) return;
    const auto now = SteadyClock::now();
    relieve_stall(now);
    if (now >= next_scan) {
      expire(now);
      next_scan = now + scan_every;
    }
  }
}

void ConnectionPoller::expire(SteadyClock::time_point now) {
  const std::lock_guard lock(registry_mutex_);
  for (PolledConnection* c : registry_) {
    if (c->armed.load(std::memory_order_acquire) &&
        c->deadline.load(std::memory_order_relaxed) <= ticks(now) && !c->expired.exchange(true)) {
      ::shutdown(c->fd, SHUT_RD);  // wakes a worker, which answers 408 or closes
    }
  }
}

void ConnectionPoller::relieve_stall(SteadyClock::time_point now) {
  for (std::size_t i = 0; i < workers_.size(); ++i) {
    const SteadyClock::rep since = busy_since_[i].load(std::memory_order_relaxed);
    if (since == 0 ||
        now - SteadyClock::time_point(SteadyClock::duration(since)) < settings_.stall_limit) {
      return;  // a worker waits for requests, or took its request only just now
    }
  }
  pollfd p{epoll_fd_, POLLIN, 0};
  if (::poll(&p, 1, 0) <= 0) return;  // no request waits
  if (stand_ins_.load() >= settings_.max_threads / 2) return;
  ++stand_ins_;
  own_threads_.enqueue([this] {
    work(0, true);
    --stand_ins_;
  });
}

}  // namespace ehatune::server::detail
