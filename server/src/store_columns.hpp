#pragma once
// What the SQL job stores (sqlite_job_store.cpp, postgres_job_store.cpp) share: how values are
// written to columns and read back, and the columns a JobSummary is read from. Both schemas
// keep times as nanoseconds since the Unix epoch in 64-bit integer columns (exact for
// std::chrono::system_clock) and documents as compact JSON text.

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <string_view>

#include "ehatune/server/job_record.hpp"

namespace ehatune::server::detail {

/// [ns] since the Unix epoch.
inline std::int64_t to_ns(TimePoint t) {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(t.time_since_epoch()).count();
}

inline TimePoint from_ns(std::int64_t ns) {
  return TimePoint(std::chrono::duration_cast<TimePoint::duration>(std::chrono::nanoseconds(ns)));
}

/// Compact JSON text; invalid UTF-8 is replaced rather than refused.
inline std::string dump(const nlohmann::json& j) {
  return j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

inline std::int64_t to_int(std::size_t v) {
  return static_cast<std::int64_t>(v);
}

/// A count read back; a negative value (never written) reads as 0.
inline std::size_t to_size(std::int64_t v) {
  return v < 0 ? 0 : static_cast<std::size_t>(v);
}

/// The sequence of a job id the manager gave; a malformed one is a programming error.
inline std::int64_t sequence_of(std::string_view id) {
  const auto s = job_sequence(id);
  if (!s) throw std::logic_error("job store: malformed job id " + std::string(id));
  return static_cast<std::int64_t>(*s);
}

/// The columns of table `jobs` a JobSummary is read from, in the order both stores' readers
/// take them (0 sequence ... 19 has_result, 20 run_seconds).
inline constexpr std::string_view kSummaryColumns =
    "sequence, name, status, spec, fingerprint, idempotency_key, iteration, iterations, "
    "evaluations, best_cost, best_status, best_gains, created_at, started_at, finished_at, "
    "error_code, error_message, stop_reason, cancel_requested, "
    "EXISTS (SELECT 1 FROM results r WHERE r.job = jobs.sequence), run_seconds";

}  // namespace ehatune::server::detail
