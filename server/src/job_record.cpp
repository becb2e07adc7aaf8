#include "ehatune/server/job_record.hpp"

#include <charconv>

#include "ehatune/wire/enum_names.hpp"

namespace ehatune::server {

static_assert(kJobStatuses.size() == wire::kJobStatusNames.size());

std::string_view to_string(JobStatus status) {
  return wire::enum_name(wire::kJobStatusNames, status);
}

std::optional<JobStatus> job_status_from_string(std::string_view name) {
  return wire::enum_value<JobStatus>(wire::kJobStatusNames, name);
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

namespace ehatune::server {

HistoryEntry make_history_entry(std::size_t iteration, const nlohmann::json& entry) {
  return HistoryEntry{iteration,
                      entry.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace)};
}

std::string history_array(const std::vector<HistoryEntry>& entries) {
  std::string out;
  append_history_array(entries, out);
  return out;
}

void append_history_array(std::span<const HistoryEntry> entries, std::string& out) {
  std::size_t size = out.size() + 2;
  for (const HistoryEntry& e : entries) size += e.json.size() + 1;
  out.reserve(size);
  out += '[';
  for (std::size_t i = 0; i < entries.size(); ++i) {
    if (i > 0) out += ',';
    out += entries[i].json;
  }
  out += ']';
}

}  // namespace ehatune::server
