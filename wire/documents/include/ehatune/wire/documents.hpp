#pragma once
/// @file documents.hpp
/// The service's JSON documents (README.md "HTTP API") as plain values, with their readers, and
/// the writers of the documents that are made of plain values only (job, progress, error). This
/// is the core-free part of the wire layer (target ehatune::wire_documents, nlohmann-json only):
/// the client and the C interface link it, so a lab tool needs neither Eigen nor oneTBB nor
/// Highway. The documents made from engine values (result, simulation, Ziegler-Nichols, history
/// entries, spec) are written by ehatune::wire (result_json.hpp, job_spec_json.hpp), which also
/// converts these values to the engine's types (core_documents.hpp).
///
/// Units are the documents': metres, seconds, volts. Every value keeps the document it was read
/// from in `raw`, so nothing the server sends is lost. Keys a job without a feature does not
/// have (constraints, scenarios, polish, identification, ...) read as empty/nullopt.
///
/// The readers throw DocumentError when a document is not what the API describes.

#include <cstddef>
#include <cstdint>
#include <limits>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace ehatune::wire::doc {

/// A document that does not have the shape the API describes. `path` is a JSON pointer.
class DocumentError : public std::runtime_error {
 public:
  DocumentError(const std::string& path, const std::string& message)
      : std::runtime_error(message + (path.empty() ? std::string() : " (at " + path + ")")),
        path_(path) {}
  [[nodiscard]] const std::string& path() const { return path_; }

 private:
  std::string path_;
};

// --- enums (named by the tables of enum_names.hpp) --------------------------------------------

/// Where a job is in its life (kJobStatusNames).
enum class JobState { queued, running, succeeded, failed, cancelled };
/// How one closed-loop run ended (kSimStatusNames).
enum class SimStatus { ok, diverged, stroke_limit, cancelled };
/// The controller (kControllerTypeNames).
enum class ControllerType { pid, smc_pid };
/// A history entry's phase (kPhaseNames).
enum class Phase { pso, polish };
/// The Nelder-Mead move of a polish history entry (kPolishStepNames).
enum class PolishStep { initial, reflect, expand, contract, shrink };
/// Why the polish stopped (kPolishStopNames).
enum class PolishStop { evaluations, converged, cancelled };
/// How the scenarios' costs make the result's cost (kAggregateNames).
enum class AggregateMethod { mean, worst, cvar };
/// Where a scenario comes from (kScenarioSourceNames).
enum class ScenarioSource { list, uncertainty };
/// What data an identification fitted (kIdentificationModeNames).
enum class IdentificationMode { open_loop, closed_loop };
/// The side of a constraint (kBoundNames): max (value <= limit) or min (value >= limit).
enum class Bound { max, min };

[[nodiscard]] std::string_view to_string(JobState value);
[[nodiscard]] std::string_view to_string(SimStatus value);
[[nodiscard]] std::string_view to_string(ControllerType value);
[[nodiscard]] std::string_view to_string(Phase value);
[[nodiscard]] std::string_view to_string(PolishStep value);
[[nodiscard]] std::string_view to_string(PolishStop value);
[[nodiscard]] std::string_view to_string(AggregateMethod value);
[[nodiscard]] std::string_view to_string(ScenarioSource value);
[[nodiscard]] std::string_view to_string(IdentificationMode value);
[[nodiscard]] std::string_view to_string(Bound value);
[[nodiscard]] std::optional<JobState> job_state_from_string(std::string_view text);
/// succeeded, failed or cancelled.
[[nodiscard]] bool is_finished(JobState state);

// --- job, progress, list, error ---------------------------------------------------------------

/// `progress` of a job.
struct JobProgressInfo {
  std::size_t iteration = 0;   ///< iterations done
  std::size_t iterations = 0;  ///< the budget (the PSO's, also while polishing)
  std::size_t evaluations = 0;
  double fraction = 0.0;                  ///< [0, 1]
  std::optional<double> elapsed_seconds;  ///< since it started [s]
  std::optional<double> eta_seconds;      ///< server's estimate [s]; 0 once finished
  std::optional<Phase> phase;             ///< "polish" while a polishing job polishes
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

/// The API's error answer `{"error": {code, message, path}}`. `path` is a JSON pointer into the
/// request body, "query:NAME" or "header:NAME", or "".
struct ErrorInfo {
  std::string code;
  std::string message;
  std::string path;
};

// --- runs and results --------------------------------------------------------------------------

/// Parallel-form PID gains: u = kp e + ki \int e + kd de/dt [V/m, V/(m s), V s/m].
struct PidGains {
  double kp = 0.0, ki = 0.0, kd = 0.0;
};
/// Standard form kp (1 + 1/(ti s) + td s); ti infinite without integral action [V/m, s, s].
struct StandardGains {
  double kp = 0.0, ti = std::numeric_limits<double>::infinity(), td = 0.0;
};
/// The sliding-mode settings (docs/model.md "SMC"): reaching gain lambda, switching gain k_s [V],
/// boundary layer phi of the tanh.
struct SmcParams {
  double lambda = 0.0, k_s = 0.0, phi = 0.0;
};

/// Gains of a controller as the service writes them (wire::gains_to_json).
struct ControllerGains {
  ControllerType controller = ControllerType::smc_pid;
  PidGains parallel{};
  SmcParams smc{};
  std::optional<StandardGains> standard;  ///< absent when kp = 0
};

/// The metrics of one run (docs/model.md "Metrics"; e_k = x_r - x_p at the control instants,
/// T_c the control period).
struct Metrics {
  double rmse = 0.0;                         ///< sqrt(mean e_k^2) [m]
  double iae = 0.0;                          ///< sum |e_k| T_c [m s]
  double ise = 0.0;                          ///< sum e_k^2 T_c [m^2 s]
  double itae = 0.0;                         ///< sum t_k |e_k| T_c [m s^2]
  double max_abs_error = 0.0;                ///< max |e_k| [m]
  double control_effort = 0.0;               ///< sum u_k^2 T_c [V^2 s]
  double chattering = 0.0;                   ///< sum |u_k - u_(k-1)| [V]
  double saturation_fraction = 0.0;          ///< share of samples with |u_unsat| >= u_max [-]
  std::size_t samples = 0;                   ///< N, the samples taken
  std::optional<double> overshoot;           ///< [%] (step references only; JSON "overshoot")
  std::optional<double> rise_time;           ///< 10 % -> 90 % of the step [s]
  std::optional<double> settling_time;       ///< last entry into the 2 % band, from t0 [s]
  std::optional<double> steady_state_error;  ///< mean e_k over the last 10 % of samples [m]

  [[nodiscard]] bool has_step_metrics() const {
    return overshoot || rise_time || settling_time || steady_state_error;
  }
};

/// One sample of a trace [s, m, m, V, m].
struct TracePoint {
  double t = 0.0, x_r = 0.0, x_p = 0.0, u = 0.0, e = 0.0;
};

/// One iteration, as the history and the event stream carry it.
struct IterationProgress {
  std::size_t iteration = 0;         ///< 1-based; polish entries continue after the PSO's
  std::size_t total_iterations = 0;  ///< the job's budget (0 when unknown)
  std::size_t evaluations = 0;       ///< evaluations so far
  double gbest_cost = 0.0;
  std::string gbest_status;               ///< "ok", "diverged", "stroke_limit"
  nlohmann::json gbest;                   ///< the tuned parameters by name: {"kp": ..., ...}
  std::optional<bool> gbest_feasible;     ///< ok and meeting every constraint
  std::optional<double> gbest_violation;  ///< total constraint violation (0 when feasible)
  double best_cost = 0.0;                 ///< best of this iteration
  std::optional<double> mean_cost;        ///< over its successful evaluations
  std::size_t failed = 0;
  double diversity = 0.0;
  std::optional<Phase> phase;      ///< only in jobs with a polish
  std::optional<PolishStep> step;  ///< the Nelder-Mead move of a polish entry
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

/// One constraint on the final gains' run: `constraints.METRIC.max|min`.
struct ConstraintResult {
  std::string metric;  ///< a metric name ("overshoot", "rmse", ...)
  Bound bound = Bound::max;
  double value = 0.0;      ///< the metric on the run
  double limit = 0.0;      ///< the spec's limit
  double margin = 0.0;     ///< how far inside the limit (negative: outside)
  double violation = 0.0;  ///< how far outside (0 when met)
};

/// The re-check of the final gains at step/10 (`recheck`).
struct Recheck {
  double step = 0.0;       ///< the fine step [s]
  double cost = 0.0;       ///< at the job's step
  double cost_fine = 0.0;  ///< at step/10
  double rel = 0.0;        ///< |cost_fine - cost| / |cost|
  double tolerance = 0.0;
  SimStatus status_fine = SimStatus::ok;
  bool exceeded = false;  ///< rel > tolerance
};

/// `aggregate`: how the scenarios' costs made the result's cost.
struct Aggregate {
  AggregateMethod method = AggregateMethod::mean;
  std::optional<double> alpha;  ///< the CVaR tail fraction (cvar only)
  double cost = 0.0;
  std::size_t count = 0;  ///< scenarios
};

/// One scenario of a robust job: the final gains on one plant.
struct ScenarioResult {
  std::size_t index = 0;
  ScenarioSource source = ScenarioSource::list;
  nlohmann::json plant;  ///< the overrides of the nominal plant ({} = nominal)
  double cost = 0.0;
  SimStatus status = SimStatus::ok;
  std::string message;
  Metrics metrics;
  std::optional<bool> feasible;
  std::vector<ConstraintResult> constraints;
};

/// `polish`: the Nelder-Mead polish after the PSO.
struct Polish {
  std::string method;  ///< "nelder_mead"
  std::size_t budget = 0;
  std::size_t evaluations = 0;
  double cost_before = 0.0;
  double cost_after = 0.0;
  PolishStop stop = PolishStop::evaluations;
};

/// A fitted plant parameter of an identification.
struct FittedParameter {
  std::string name;  ///< a plant key ("M", "B", ...)
  double value = 0.0;
};

/// `identification`: the plant fitted to measured data.
struct Identification {
  IdentificationMode mode = IdentificationMode::open_loop;
  std::size_t samples = 0;
  std::vector<FittedParameter> parameters;  ///< in the document's key order
  double fit_rmse = 0.0;                    ///< [m]
  /// The residual series, all of one length [s, m, m, m] (simulated - measured).
  std::vector<double> t, x_p_measured, x_p_simulated, residual;
};

/// One row of the Ziegler-Nichols table: parallel and standard form.
struct ZieglerNicholsRow {
  PidGains parallel{};
  StandardGains standard{};
};

/// `POST /v1/ziegler-nichols` and a result's `ziegler_nichols`.
struct ZieglerNichols {
  bool found = false;
  std::size_t simulations = 0;
  std::uint64_t plant_steps = 0;
  std::string message;                              ///< why not found
  double ku = 0.0;                                  ///< ultimate gain [V/m]
  double tu = 0.0;                                  ///< ultimate period [s]
  std::optional<double> envelope_slope;             ///< d ln(envelope)/dt at Ku [1/s]
  std::optional<double> watch_seconds;              ///< how long it was watched at Ku [s]
  std::optional<double> envelope_slope_resolution;  ///< the resolved +- of envelope_slope [1/s]
  ZieglerNicholsRow p{}, pi{}, pid{};
  nlohmann::json raw;
};

/// One closed-loop run: `POST /v1/simulate`.
struct SimulationResult {
  SimStatus status = SimStatus::ok;
  std::string message;
  double time_reached = 0.0;  ///< [s]
  std::uint64_t plant_steps = 0;
  ControllerGains gains;
  double cost = 0.0;
  Metrics metrics;
  std::vector<TracePoint> trace;
  nlohmann::json raw;
};

/// `GET /v1/jobs/{id}/result`: what `ehatune tune` prints for the same spec. The optional parts
/// are there when the job asked for the feature (or, for feasible/constraints/warnings, when the
/// server writes them).
struct TuningResult {
  std::string method;       ///< "pso", "ziegler_nichols", "identify"
  std::string stop_reason;  ///< "iterations", "stalled", "time_budget", "cancelled"
  ControllerGains gains;    ///< the final gains
  double cost = 0.0;        ///< the aggregate in a robust job, fit_rmse in an identification
  SimStatus status = SimStatus::ok;
  std::string message;
  Metrics metrics;
  std::vector<TracePoint> trace;
  std::vector<IterationProgress> history;
  std::size_t evaluations = 0;
  double elapsed_seconds = 0.0;
  std::optional<bool> feasible;               ///< ok and meeting every constraint (every scenario)
  std::vector<ConstraintResult> constraints;  ///< on the nominal run
  std::optional<Recheck> recheck;
  std::vector<std::string> warnings;
  std::optional<Aggregate> aggregate;     ///< robust jobs
  std::vector<ScenarioResult> scenarios;  ///< robust jobs
  std::optional<Polish> polish;
  std::optional<Identification> identification;  ///< method identify
  nlohmann::json plant;  ///< method identify: the spec's plant with the fitted values (else null)
  std::optional<ZieglerNichols> ziegler_nichols;  ///< method ziegler_nichols
  nlohmann::json raw;
};

// --- readers (throw DocumentError) ------------------------------------------------------------

[[nodiscard]] JobProgressInfo progress_from_json(const nlohmann::json& j);
[[nodiscard]] JobInfo job_info_from_json(const nlohmann::json& j);
[[nodiscard]] JobPage job_page_from_json(const nlohmann::json& j);
/// `{"error": {code, message, path}}`; DocumentError when it is not one.
[[nodiscard]] ErrorInfo error_from_json(const nlohmann::json& j);
[[nodiscard]] IterationProgress iteration_from_json(const nlohmann::json& j);
[[nodiscard]] History history_from_json(const nlohmann::json& j);
[[nodiscard]] ControllerGains gains_from_json(const nlohmann::json& j);
[[nodiscard]] Metrics metrics_from_json(const nlohmann::json& j);
[[nodiscard]] SimStatus sim_status_from_json(const nlohmann::json& j);
/// A result's `constraints` object: one entry per metric and bound, in key order.
[[nodiscard]] std::vector<ConstraintResult> constraints_from_json(const nlohmann::json& j);
[[nodiscard]] SimulationResult simulation_from_json(const nlohmann::json& j);
[[nodiscard]] ZieglerNichols ziegler_nichols_from_json(const nlohmann::json& j);
[[nodiscard]] TuningResult tuning_result_from_json(const nlohmann::json& j);

// --- writers of the plain documents -------------------------------------------------------------

/// `/v1/jobs/<id>` and its sub-resources: {self, history, result, events}.
[[nodiscard]] nlohmann::json job_links(const std::string& id);
/// `{iteration, iterations, evaluations, fraction, elapsed_seconds, eta_seconds[, phase]}`.
[[nodiscard]] nlohmann::json to_json(const JobProgressInfo& progress);
/// A job: id, name, status, progress, best, timestamps, stop reason, error, links, and `spec`
/// when it is not null (the list leaves it out). job_info_from_json reads it back.
[[nodiscard]] nlohmann::json to_json(const JobInfo& job);
/// `{"error": {code, message, path}}`.
[[nodiscard]] nlohmann::json to_json(const ErrorInfo& error);

}  // namespace ehatune::wire::doc
