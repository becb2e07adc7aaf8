#pragma once
/// @file access_log.hpp
/// The structured access log: one JSON object per answered request, one per line.

#include <cstddef>
#include <iosfwd>
#include <mutex>
#include <string>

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

/// Writes lines to a stream (nullptr: discards them); safe from many threads.
class AccessLog {
 public:
  explicit AccessLog(std::ostream* out) : out_(out) {}
  void write(const AccessLogEntry& entry);

 private:
  std::ostream* out_;
  std::mutex mutex_;
};

}  // namespace ehatune::server
