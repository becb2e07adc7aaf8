#include "ehatune/server/serve.hpp"

#include <pthread.h>
#include <atomic>
#include <csignal>
#include <ctime>
#include <ostream>
#include <thread>

#include "ehatune/server/service.hpp"

namespace ehatune::server {

namespace {

/// Blocks SIGTERM and SIGINT in this thread and the threads it starts, so that only sigwait
/// sees them; restores the previous mask on scope exit.
class BlockedSignals {
 public:
  BlockedSignals() {
    sigemptyset(&set_);
    sigaddset(&set_, SIGTERM);
    sigaddset(&set_, SIGINT);
    pthread_sigmask(SIG_BLOCK, &set_, &previous_);
  }
  ~BlockedSignals() { pthread_sigmask(SIG_SETMASK, &previous_, nullptr); }
  BlockedSignals(const BlockedSignals&) = delete;
  BlockedSignals& operator=(const BlockedSignals&) = delete;

  /// The signal received within `timeout`, or 0.
  int wait(std::chrono::milliseconds timeout) const {
    const auto ns = std::chrono::duration_cast<std::chrono::nanoseconds>(timeout).count();
    const timespec ts{static_cast<std::time_t>(ns / 1'000'000'000),
                      static_cast<long>(ns % 1'000'000'000)};
    const int s = sigtimedwait(&set_, nullptr, &ts);
    return s > 0 ? s : 0;
  }

 private:
  sigset_t set_{};
  sigset_t previous_{};
};

}  // namespace

int serve(const ServerConfig& config, std::ostream& out, std::ostream& log) {
  const BlockedSignals signals;  // before any thread starts
  Service service(config, ServiceOptions{&log, nullptr, {}});
  const int port = service.bind();
  out << "ehatune serve: listening on http://" << config.host << ":" << port << " (threads "
      << (config.threads == 0 ? std::thread::hardware_concurrency() : config.threads)
      << ", max running jobs " << config.max_running_jobs << ", queue limit " << config.queue_limit
      << ")" << std::endl;

  std::atomic<bool> listen_returned{false};
  std::thread listener([&] {
    service.listen();
    listen_returned = true;
  });
  int signal = 0;
  while (signal == 0 && !listen_returned) signal = signals.wait(std::chrono::milliseconds(200));
  if (signal != 0) {
    out << "ehatune serve: " << (signal == SIGTERM ? "SIGTERM" : "SIGINT")
        << " received, shutting down" << std::endl;
  }
  const JobManager::ShutdownReport report = service.shutdown();
  listener.join();
  out << "ehatune serve: stopped; cancelled " << report.cancelled_running << " running and "
      << report.cancelled_queued << " queued job(s)" << std::endl;
  return 0;
}

}  // namespace ehatune::server
