#pragma once
/// @file types.hpp
/// The service's JSON documents (README.md "HTTP API") as typed values. Numbers, gains and metrics
/// are the engine's own types (ehatune::Metrics, PidGains, ZieglerNicholsResult), read from the
/// JSON that ehatune::wire writes; each value also keeps the server's document in `raw`, so nothing
/// the server sends is lost.
///
/// The parse functions throw ProtocolError when a document is not what the API describes; the
/// Client turns that into a ClientError of kind `protocol`.

#include <cstddef>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "ehatune/core/controller.hpp"
#include "ehatune/core/metrics.hpp"
#include "ehatune/core/simulator.hpp"
#include "ehatune/core/ziegler_nichols.hpp"

namespace ehatune::client {

/// A server document that does not have the shape the API describes. `path` is a JSON pointer.
class ProtocolError : public std::runtime_error {
 public:
  ProtocolError(const std::string& path, const std::string& message)
      : std::runtime_error(message + (path.empty() ? std::string() : " (at " + path + ")")),
        path_(path) {}
  [[nodiscard]] const std::string& path() const { return path_; }

 private:
  std::string path_;
};

/// Where a job is in its life (named as wire::kJobStatusNames, in its order).
enum class JobState { queued, running, succeeded, failed, cancelled };
[[nodiscard]] std::string_view to_string(JobState state);
[[nodiscard]] std::optional<JobState> job_state_from_string(std::string_view text);
/// succeeded, failed or cancelled.
[[nodiscard]] bool is_finished(JobState state);

/// `progress` of a job.
struct JobProgressInfo {
  std::size_t iteration = 0;   ///< iterations done
  std::size_t iterations = 0;  ///< the budget
  std::size_t evaluations = 0;
  double fraction = 0.0;                  ///< [0, 1]
  std::optional<double> elapsed_seconds;  ///< since it started
  std::optional<double> eta_seconds;      ///< server's estimate; 0 once finished
};

/// Gains of a controller as the service writes them (wire::gains_to_json).
struct ControllerGains {
  ControllerType controller = ControllerType::smc_pid;
  PidGains parallel{};                    ///< kp, ki, kd
  SmcParams smc{};                        ///< lambda, k_s, phi
  std::optional<StandardGains> standard;  ///< absent when kp = 0; ti infinite when ki = 0
};

/// A job as `GET /v1/jobs/{id}` (and the list, without `spec`) shows it.
struct JobInfo {
  std::string id;
  std::string name;
  JobState status = JobState::queued;
  JobProgressInfo progress;
  std::optional<double> best_cost;         ///< gbest so far
  std::optional<std::string> best_status;  ///< its simulation status ("ok", "diverged", ...)
  nlohmann::json best_gains;               ///< gains of gbest so far (null before iteration 1)
  std::string created_at;                  ///< RFC 3339
  std::optional<std::string> started_at, finished_at;
  std::optional<std::string> stop_reason;  ///< "iterations", "stalled", "time_budget", "cancelled"
  bool cancel_requested = false;
  std::optional<std::string> error_code, error_message;  ///< why it failed
  bool has_result = false;
  nlohmann::json spec;  ///< the normalised spec (null in lists)
  nlohmann::json raw;   ///< the server's document

  [[nodiscard]] bool finished() const { return is_finished(status); }
};

/// One page of `GET /v1/jobs`, newest first.
struct JobPage {
  std::vector<JobInfo> jobs;
  std::optional<std::string> next;  ///< the next page's link, absent on the last page
  nlohmann::json raw;
};

/// Filters of `GET /v1/jobs`.
struct ListQuery {
  std::optional<JobState> status;
  std::size_t limit = 20;             ///< 1-100
  std::optional<std::string> cursor;  ///< a job id from a previous page's `next`
};

/// One PSO iteration, as the history and the event stream carry it.
struct IterationProgress {
  std::size_t iteration = 0;         ///< 1-based
  std::size_t total_iterations = 0;  ///< the job's budget (0 when unknown)
  std::size_t evaluations = 0;       ///< evaluations so far
  double gbest_cost = 0.0;
  std::string gbest_status;         ///< "ok", "diverged", "stroke_limit"
  nlohmann::json gbest;             ///< the tuned parameters by name: {"kp": ..., "ki": ..., ...}
  double best_cost = 0.0;           ///< best of this iteration
  std::optional<double> mean_cost;  ///< over its successful evaluations
  std::size_t failed = 0;
  double diversity = 0.0;
  nlohmann::json raw;
};

/// `GET /v1/jobs/{id}/history?since=N`.
struct History {
  std::string id;
  JobState status = JobState::queued;  ///< read before the entries: when finished, they are all
  std::size_t since = 0;
  std::size_t next_since = 0;  ///< pass as `since` to get only what came after
  std::size_t iterations = 0;  ///< iterations done
  std::vector<IterationProgress> entries;
  nlohmann::json raw;
};

/// One closed-loop run: `POST /v1/simulate`, and the rows of a tuning result.
struct SimulationResult {
  SimStatus status = SimStatus::ok;
  std::string message;
  double time_reached = 0.0;
  std::uint64_t plant_steps = 0;
  ControllerGains gains;
  double cost = 0.0;
  Metrics metrics;
  std::vector<TracePoint> trace;
  nlohmann::json raw;
};

/// `GET /v1/jobs/{id}/result`: what `ehatune tune` prints for the same spec.
struct TuningResult {
  std::string method;       ///< "pso", "ziegler_nichols"
  std::string stop_reason;  ///< "iterations", "stalled", "time_budget", "cancelled"
  ControllerGains gains;    ///< the final gains
  double cost = 0.0;
  SimStatus status = SimStatus::ok;
  std::string message;
  Metrics metrics;
  std::vector<TracePoint> trace;
  std::vector<IterationProgress> history;
  std::size_t evaluations = 0;
  double elapsed_seconds = 0.0;
  std::optional<ZieglerNicholsResult> ziegler_nichols;  ///< for method ziegler_nichols
  nlohmann::json raw;
};

// Parsers (throw ProtocolError).
[[nodiscard]] JobInfo job_info_from_json(const nlohmann::json& j);
[[nodiscard]] JobPage job_page_from_json(const nlohmann::json& j);
[[nodiscard]] IterationProgress iteration_from_json(const nlohmann::json& j);
[[nodiscard]] History history_from_json(const nlohmann::json& j);
[[nodiscard]] ControllerGains gains_from_json(const nlohmann::json& j);
[[nodiscard]] Metrics metrics_from_json(const nlohmann::json& j);
[[nodiscard]] SimStatus sim_status_from_json(const nlohmann::json& j);
[[nodiscard]] SimulationResult simulation_from_json(const nlohmann::json& j);
[[nodiscard]] TuningResult tuning_result_from_json(const nlohmann::json& j);
/// `POST /v1/ziegler-nichols` (wire::to_json(ZieglerNicholsResult)); `message` when not found.
[[nodiscard]] ZieglerNicholsResult ziegler_nichols_from_json(const nlohmann::json& j);

}  // namespace ehatune::client
