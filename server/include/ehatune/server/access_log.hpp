#pragma once
/// @file access_log.hpp
/// The structured access log: one JSON object per answered request, one per line.

#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <iosfwd>
#include <mutex>
#include <string>
#include <thread>

#include "ehatune/server/job_record.hpp"

namespace ehatune::server {

struct AccessLogEntry {
  TimePoint time{};  ///< when the answer was sent
  std::string method;
  std::string path;   ///< without the query
  std::string route;  ///< matched route path, or "unmatched"
  int status = 0;
  double duration_ms = 0.0;  ///< from the request's headers to the end of the answer
  std::size_t bytes = 0;     ///< body bytes sent
  std::string remote;        ///< client address
};

/// `{"time","method","path","route","status","duration_ms","bytes","remote"}`, no newline.
[[nodiscard]] std::string format_access_log(const AccessLogEntry& entry);

/// Writes lines to a stream (nullptr: discards them); safe from many threads. A line is
/// formatted by the thread that answered the request and written by a thread of the log's own,
/// which gathers the lines of a few milliseconds into one write: under load the log costs no
/// system call per request. flush() and the destructor write out every line logged before.
class AccessLog {
 public:
  explicit AccessLog(std::ostream* out);
  ~AccessLog();
  AccessLog(const AccessLog&) = delete;
  AccessLog& operator=(const AccessLog&) = delete;

  void write(const AccessLogEntry& entry);
  /// Returns once every line written before is in the stream (and the stream flushed).
  void flush();

 private:
  void run();

  std::ostream* out_;
  std::mutex mutex_;
  std::condition_variable wake_;     ///< lines are pending, or the log stops
  std::condition_variable written_;  ///< a batch went out
  std::string pending_;
  std::uint64_t logged_ = 0;   ///< lines handed to write()
  std::uint64_t flushed_ = 0;  ///< of those, in the stream
  bool stop_ = false;
  std::thread writer_;
};

}  // namespace ehatune::server
