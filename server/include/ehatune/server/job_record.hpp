#pragma once
/// @file job_record.hpp
/// What the service knows about a tuning job: its status, progress, current best, timestamps and
/// error, as plain values. The job store keeps these; readers get copies.

#include <array>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace ehatune::server {

/// Wall-clock time of job events (UTC on the wire).
using TimePoint = std::chrono::system_clock::time_point;

/// Life cycle: queued -> running -> succeeded | failed | cancelled (queued -> cancelled too).
enum class JobStatus { queued, running, succeeded, failed, cancelled };

/// Every status, in life-cycle order (for metrics and docs).
inline constexpr std::array kJobStatuses{JobStatus::queued, JobStatus::running,
                                         JobStatus::succeeded, JobStatus::failed,
                                         JobStatus::cancelled};

[[nodiscard]] std::string_view to_string(JobStatus status);
/// The status named `name`, or nullopt.
[[nodiscard]] std::optional<JobStatus> job_status_from_string(std::string_view name);
/// succeeded, failed or cancelled: nothing will change any more.
[[nodiscard]] bool is_finished(JobStatus status);

/// Why a job failed: a stable machine-readable code and a sentence for people.
struct JobError {
  std::string code;  ///< "simulation_failed" (the best gains' run failed), "job_error" (exception)
  std::string message;
};

/// How far a job has come.
struct JobProgress {
  std::size_t iteration = 0;    ///< PSO iterations completed
  std::size_t iterations = 0;   ///< PSO iteration budget (1 for a Ziegler-Nichols job)
  std::size_t evaluations = 0;  ///< candidate simulations run so far
};

/// The best controller found so far.
struct JobBest {
  double cost = 0.0;     ///< objective value of the best candidate
  std::string status;    ///< SimStatus of its simulation ("ok", "diverged", ...)
  nlohmann::json gains;  ///< wire::gains_to_json: parallel and standard form, SMC settings
};

/// Everything about a job except its history and result, which can be large.
struct JobSummary {
  std::string id;              ///< "job-<sequence>"
  std::uint64_t sequence = 0;  ///< 1, 2, ... in submission order
  std::string name;            ///< the spec's free label
  JobStatus status = JobStatus::queued;
  nlohmann::json spec;  ///< the normalised spec (every default filled in)
  JobProgress progress;
  std::optional<JobBest> best;
  TimePoint created_at{};
  std::optional<TimePoint> started_at;
  std::optional<TimePoint> finished_at;
  std::optional<JobError> error;           ///< set when failed
  std::optional<std::string> stop_reason;  ///< the core's StopReason once finished
  bool cancel_requested = false;
  std::string idempotency_key;  ///< empty when none was given
  std::string fingerprint;      ///< identifies the spec, to tell a retry from a new request
  bool has_result = false;      ///< a result document is stored
  /// Running time up to the last recorded iteration, over all the job's runs (no downtime).
  double run_seconds = 0.0;
};

/// A job about to be stored.
struct NewJob {
  std::string name;
  nlohmann::json spec;  ///< normalised
  std::size_t iterations = 0;
  std::string idempotency_key;
  std::string fingerprint;
  TimePoint created_at{};
};

/// One history entry as it is kept and served: its iteration as a number and the entry's JSON
/// text, serialised once when the iteration was recorded. Stores keep both; readers splice the
/// text into their answers (history pages, event streams) and nobody parses it back.
struct HistoryEntry {
  std::size_t iteration = 0;  ///< the PSO iteration (1, 2, ...)
  std::string json;           ///< wire::to_json(IterationReport, mapping), dumped compactly
  bool operator==(const HistoryEntry&) const = default;
};

/// The entry of `iteration` with `entry`'s compact text (invalid UTF-8 replaced, as every
/// document the service writes).
[[nodiscard]] HistoryEntry make_history_entry(std::size_t iteration, const nlohmann::json& entry);

/// `[e1,e2,...]`: the entries' texts spliced into one JSON array, byte-identical to dumping the
/// parsed entries as an array.
[[nodiscard]] std::string history_array(const std::vector<HistoryEntry>& entries);
/// history_array(entries) appended to `out`.
void append_history_array(std::span<const HistoryEntry> entries, std::string& out);

/// One finished iteration as the store records it.
struct IterationUpdate {
  HistoryEntry entry;  ///< one history entry (make_history_entry of wire::to_json(report, mapping))
  JobProgress progress;
  JobBest best;
  double elapsed_seconds = 0.0;  ///< the job's running time up to here, over all its runs
};

/// How a job ended.
struct JobOutcome {
  JobStatus status = JobStatus::succeeded;
  std::optional<JobError> error;
  std::optional<std::string> stop_reason;
  std::optional<nlohmann::json> result;  ///< what `ehatune tune` prints for the same spec
  std::optional<JobProgress> progress;   ///< final progress, when known
  std::optional<JobBest> best;           ///< final best, when known
  TimePoint finished_at{};
};

/// The id of the job with `sequence`, and back (nullopt when `id` is not of that form).
[[nodiscard]] std::string job_id(std::uint64_t sequence);
[[nodiscard]] std::optional<std::uint64_t> job_sequence(std::string_view id);

}  // namespace ehatune::server
