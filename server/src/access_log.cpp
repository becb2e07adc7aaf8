#include "ehatune/server/access_log.hpp"

#include <chrono>
#include <cmath>
#include <nlohmann/json.hpp>
#include <ostream>

#include "timestamp.hpp"

namespace ehatune::server {

std::string format_access_log(const AccessLogEntry& e) {
  const nlohmann::ordered_json line{
      {"time", detail::format_timestamp(e.time)},
      {"method", e.method},
      {"path", e.path},
      {"route", e.route},
      {"status", e.status},
      {"duration_ms", std::round(e.duration_ms * 1000.0) / 1000.0},
      {"bytes", e.bytes},
      {"remote", e.remote},
  };
  // Invalid UTF-8 in a request path must not break the log line.
  return line.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

namespace {

/// How long the writer gathers lines before one write (the first line of a quiet spell waits
/// this long at most).
constexpr std::chrono::milliseconds kGather{5};

}  // namespace

AccessLog::AccessLog(std::ostream* out) : out_(out) {
  if (out_) writer_ = std::thread([this] { run(); });
}

AccessLog::~AccessLog() {
  if (!writer_.joinable()) return;
  {
    const std::lock_guard lock(mutex_);
    stop_ = true;
  }
  wake_.notify_one();
  writer_.join();
}

void AccessLog::write(const AccessLogEntry& entry) {
  if (!out_) return;
  std::string line = format_access_log(entry);
  line += '\n';
  bool first = false;
  {
    const std::lock_guard lock(mutex_);
    first = pending_.empty();
    pending_ += line;
    ++logged_;
  }
  if (first) wake_.notify_one();
}

void AccessLog::flush() {
  if (!out_) return;
  std::unique_lock lock(mutex_);
  const std::uint64_t target = logged_;
  wake_.notify_one();
  written_.wait(lock, [&] { return flushed_ >= target; });
}

void AccessLog::run() {
  std::unique_lock lock(mutex_);
  for (;;) {
    wake_.wait(lock, [&] { return stop_ || !pending_.empty(); });
    if (pending_.empty()) return;  // stopping, everything written
    if (!stop_) {
      // Gather: the lines of the next few milliseconds go out with this one.
      wake_.wait_for(lock, kGather, [&] { return stop_; });
    }
    std::string batch;
    batch.swap(pending_);
    const std::uint64_t lines = logged_;
    lock.unlock();
    out_->write(batch.data(), static_cast<std::streamsize>(batch.size()));
    out_->flush();
    lock.lock();
    flushed_ = lines;
    written_.notify_all();
  }
}

}  // namespace ehatune::server
