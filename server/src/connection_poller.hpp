#pragma once
// How plain-HTTP connections are served: every open keep-alive connection waits in one epoll
// set, and a few worker threads take turns waiting in it; the worker that a request wakes reads
// it, answers it on the spot and puts the connection back.
//
// A connection between requests costs no thread. It is registered one-shot (EPOLLONESHOT), so
// exactly one thread owns it at any time: the worker its event woke, until that worker re-arms
// it (the last thing the worker does with it) or closes it. Only the owner reads, writes or
// closes a connection; a request costs one wake-up and no hand-off between threads.
//
// A sweeper thread ends what must not wait: a connection idle past keep_alive_timeout, or whose
// request head has not come within header_timeout of its first byte, is marked expired and its
// read side shut down, which wakes a worker (the owner then answers 408 to a head that came too
// slowly and closes). The sweeper touches connections only under the registry's lock, and owners
// delete them only after leaving the registry under that lock.
//
// Requests that would hold a worker for long get threads of their own (a ConnectionThreads pool
// that grows on demand): event streams (the `lasting` predicate), and requests whose body is not
// in yet (a slow upload, `Expect: 100-continue`, a chunked body). When every worker has been busy
// with one request for longer than `stall_limit` (a store that blocks) while requests wait, the
// sweeper adds a stand-in worker from that pool (it leaves after a short idle spell): the service
// keeps answering when every worker is stuck. So under load the runnable HTTP threads are the
// workers, not one per connection.

#include <sys/types.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <thread>
#include <unordered_set>
#include <vector>

#include "connection_stream.hpp"
#include "connection_threads.hpp"

namespace ehatune::server::detail {

/// A plain connection and where it is between requests.
struct PolledConnection {
  PolledConnection(int socket, int wake_fd, std::chrono::milliseconds io_timeout,
                   std::size_t requests)
      : fd(socket), stream(socket, nullptr, wake_fd, io_timeout), requests_left(requests) {}

  int fd;
  ConnectionStream stream;
  std::size_t requests_left;  ///< requests it may still carry (keep-alive max count)
  bool reading_head = false;  ///< bytes of a request are in, its head is not yet
  // Read by the sweeper (under the registry's lock) while the connection is armed.
  std::atomic<bool> armed{false};    ///< waiting in the epoll set
  std::atomic<bool> expired{false};  ///< ended by the sweeper or the stop
  /// While armed: the idle limit, or once a request's first bytes came, its header limit
  /// [steady-clock ticks].
  std::atomic<SteadyClock::rep> deadline{0};
};

struct PollerSettings {
  std::size_t workers = 2;  ///< threads waiting for requests and answering them
  std::chrono::milliseconds keep_alive_timeout{5000};
  std::chrono::milliseconds header_timeout{5000};
  std::chrono::milliseconds io_timeout{10000};
  /// Every worker busy with one request this long while requests wait: a stand-in worker joins.
  std::chrono::milliseconds stall_limit{50};
  std::size_t warm_threads = 16;  ///< own-thread pool: threads kept when idle
  std::size_t max_threads = 1088;
  std::string header_timeout_answer;  ///< the 408 answer (whole) of a head too slow
};

struct PollerStats {
  std::uint64_t header_timeouts = 0;  ///< heads that did not arrive within header_timeout
  /// Served on a thread of their own: event streams, bodies not all in.
  std::uint64_t own_thread_requests = 0;
  /// Answered by stand-in workers, while every worker was stuck.
  std::uint64_t stalled_requests = 0;
};

class ConnectionPoller {
 public:
  /// Answers the request whose head is buffered (and those pipelined behind it); false when
  /// the connection must close.
  using Serve = std::function<bool(PolledConnection&)>;
  /// A request that holds its thread for as long as it likes (an event stream), from its head.
  using Lasting = std::function<bool(std::string_view head)>;

  /// `wake_fd`: the front's eventfd that stop raises (blocking reads of a request end on it).
  /// `closed` runs once per connection closed.
  ConnectionPoller(PollerSettings settings, int wake_fd, Serve serve, Lasting lasting,
                   std::function<void()> closed);
  ~ConnectionPoller();
  ConnectionPoller(const ConnectionPoller&) = delete;
  ConnectionPoller& operator=(const ConnectionPoller&) = delete;

  /// Takes over an accepted plain socket (any thread), for up to `requests` requests.
  void adopt(int fd, std::size_t requests);
  /// Waiting connections close now; those being answered close after their answer.
  void begin_stop();
  /// begin_stop(), then waits for the answers in flight and joins every thread. Idempotent.
  void stop();

  [[nodiscard]] PollerStats stats() const;

 private:
  /// A worker's loop; a stand-in returns after an idle spell.
  void work(std::size_t slot, bool stand_in);
  /// The owner's turn with a connection whose event fired.
  void readable(PolledConnection* c);
  /// Answers what is buffered, on this thread or one of its own.
  void dispatch(PolledConnection* c);
  void serve(PolledConnection* c);
  [[nodiscard]] bool needs_own_thread(const PolledConnection& c) const;
  /// Back into the epoll set, with its deadline; the owner's last touch.
  void rearm(PolledConnection* c, SteadyClock::time_point deadline);
  /// Leaves the registry, closes, deletes.
  void retire(PolledConnection* c);
  void sweep_loop();
  void expire(SteadyClock::time_point now);
  void relieve_stall(SteadyClock::time_point now);
  [[nodiscard]] bool stopping() const { return stopping_.load(std::memory_order_acquire); }

  PollerSettings settings_;
  int wake_fd_;
  Serve serve_;
  Lasting lasting_;
  std::function<void()> closed_;
  int epoll_fd_ = -1;
  int stop_fd_ = -1;  ///< eventfd in the epoll set (level-triggered): raised, every worker ends

  std::mutex registry_mutex_;
  std::unordered_set<PolledConnection*> registry_;
  std::atomic<bool> stopping_{false};

  /// Per worker: when it took the request it is answering, 0 while it waits [ticks].
  std::unique_ptr<std::atomic<SteadyClock::rep>[]> busy_since_;
  std::atomic<std::size_t> stand_ins_{0};

  std::mutex sweep_mutex_;
  std::condition_variable sweep_wake_;
  bool sweep_quit_ = false;

  std::atomic<std::uint64_t> header_timeouts_{0};
  std::atomic<std::uint64_t> own_thread_{0};
  std::atomic<std::uint64_t> stalled_{0};

  ConnectionThreads own_threads_;
  std::vector<std::thread> workers_;
  std::thread sweeper_;
  std::once_flag stopped_;
};

}  // namespace ehatune::server::detail
