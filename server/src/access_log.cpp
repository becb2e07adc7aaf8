#include "ehatune/server/access_log.hpp"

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

void AccessLog::write(const AccessLogEntry& entry) {
  if (!out_) return;
  const std::string line = format_access_log(entry);
  const std::lock_guard lock(mutex_);
  *out_ << line << '\n';
  out_->flush();
}

}  // namespace ehatune::server
