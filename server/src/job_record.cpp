#include "ehatune/server/job_record.hpp"

#include <charconv>

namespace ehatune::server {

std::string_view to_string(JobStatus status) {
  switch (status) {
    case JobStatus::queued:
      return "queued";
    case JobStatus::running:
      return "running";
    case JobStatus::succeeded:
      return "succeeded";
    case JobStatus::failed:
      return "failed";
    case JobStatus::cancelled:
      return "cancelled";
  }
  return "unknown";
}

std::optional<JobStatus> job_status_from_string(std::string_view name) {
  for (JobStatus s : kJobStatuses) {
    if (to_string(s) == name) return s;
  }
  return std::nullopt;
}

bool is_finished(JobStatus status) {
  return status == JobStatus::succeeded || status == JobStatus::failed ||
         status == JobStatus::cancelled;
}

namespace {
constexpr std::string_view kIdPrefix = "job-";
}

std::string job_id(std::uint64_t sequence) {
  return std::string(kIdPrefix) + std::to_string(sequence);
}

std::optional<std::uint64_t> job_sequence(std::string_view id) {
  if (!id.starts_with(kIdPrefix)) return std::nullopt;
  const std::string_view digits = id.substr(kIdPrefix.size());
  if (digits.empty() || digits.size() > 19 || digits.front() == '0') return std::nullopt;
  std::uint64_t value = 0;
  const auto [ptr, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), value);
  if (ec != std::errc() || ptr != digits.data() + digits.size()) return std::nullopt;
  return value;
}

}  // namespace ehatune::server
