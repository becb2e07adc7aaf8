#pragma once
/// @file result_json.hpp
/// JSON form of what jobs produce: metrics, traces, iteration reports, ZN results, outcomes.

#include <nlohmann/json.hpp>

#include "ehatune/core/job.hpp"

namespace ehatune::wire {

[[nodiscard]] nlohmann::json to_json(const Metrics& metrics);
/// Trace as columns: {"t": [...], "x_r": [...], "x_p": [...], "u": [...], "e": [...]}.
[[nodiscard]] nlohmann::json trace_to_json(const std::vector<TracePoint>& trace);
/// Gains of a controller, in parallel and standard form, with the SMC settings.
[[nodiscard]] nlohmann::json gains_to_json(const ControllerParams& params);
/// Named values of the tuned dimensions for a candidate in optimiser coordinates.
[[nodiscard]] nlohmann::json candidate_to_json(const ParameterMapping& mapping,
                                               std::span<const double> x);
/// One PSO iteration, with gbest as named parameter values.
[[nodiscard]] nlohmann::json to_json(const IterationReport& report,
                                     const ParameterMapping& mapping);
[[nodiscard]] nlohmann::json to_json(const ZieglerNicholsResult& zn);
/// `{status, message, time_reached, plant_steps, cost, metrics, trace}` of one run.
[[nodiscard]] nlohmann::json to_json(const SimulationOutcome& outcome);
/// The result of a tuning job, what `ehatune tune` prints and `GET /v1/jobs/{id}/result` answers:
/// gains, cost, status, metrics, trace, history, evaluations, stop reason, elapsed seconds, the
/// normalised spec (and the ZN experiment for that method). `earlier_history`: the entries of
/// the iterations before a resume (as to_json(IterationReport) wrote them; the outcome carries
/// only the iterations it ran), so the history is the whole run's.
[[nodiscard]] nlohmann::json to_json(const TuningOutcome& outcome, const JobSpec& spec,
                                     const std::vector<nlohmann::json>& earlier_history = {});

}  // namespace ehatune::wire
