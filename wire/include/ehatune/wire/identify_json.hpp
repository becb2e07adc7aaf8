#pragma once
/// @file identify_json.hpp
/// The JSON of plant identification (tuner.method "identify"): the spec's `tuner.identify` box
/// and top-level `data`, and the result's `identification` and `plant` (docs/model.md
/// "Identification"; the shapes of /work/notes/contract.md). parse_job_spec and to_json(JobSpec)
/// read and write the spec keys through here; to_json(TuningOutcome) the result keys.

#include <nlohmann/json.hpp>
#include <span>
#include <string>
#include <vector>

#include "ehatune/core/job.hpp"

namespace ehatune::wire {

/// `tuner.identify`: `{PARAM: [lower, upper], ...}` over the rig parameter names of `plant` but
/// `u_max`, in RigParams order (log10 search when `lower > 0` and `upper > 10 lower`). Throws
/// SpecError naming `path/PARAM`.
[[nodiscard]] std::vector<IdentifiedDimension> read_identify(const nlohmann::json& j,
                                                             const std::string& path);
/// `data`: `{t, u, x_p}` (open loop) or `{t, x_r, x_p}` (closed loop), arrays of finite numbers
/// of equal length, 10 to 1e6 samples. Throws SpecError naming the path (e.g. `/data/x_p`).
/// The grid and order checks need the control period: check_identification().
[[nodiscard]] MeasuredData read_data(const nlohmann::json& j, const std::string& path);
/// Cross-field rules of an identification spec: method identify with both `tuner.identify` and
/// `data`, neither elsewhere; the box's ends physical with the rest of `plant`; times increasing
/// on the control grid (`/data/t/17: not increasing`); references within the stroke; no
/// constraints; the replay within the step limits. Throws SpecError.
void check_identification(const JobSpec& spec, const JobLimits& limits);

/// `tuner.identify` as written in the normalised spec.
[[nodiscard]] nlohmann::json identify_to_json(const std::vector<IdentifiedDimension>& dims);
/// `data` as written in the normalised spec (`u` or `x_r` by the mode).
[[nodiscard]] nlohmann::json data_to_json(const MeasuredData& data);

/// The spec's `plant` object (every key, `nominal` when the spec overrides it) with `rig`.
[[nodiscard]] nlohmann::json plant_to_json(const JobSpec& spec, const RigParams& rig);
/// `identification`: `{mode, samples, parameters, fit_rmse, residual: {t, x_p_measured,
/// x_p_simulated, residual}}`, the residual `x_p_sim - x_p` every k-th sample, at most
/// `trace_points` of them (0: none), as the trace is decimated.
[[nodiscard]] nlohmann::json identification_to_json(const IdentificationOutcome& outcome,
                                                    std::size_t trace_points);

/// One history entry of the spec's job: its `gbest` names the tuned gains (PSO) or the fitted
/// rig parameters (identify).
[[nodiscard]] nlohmann::json iteration_to_json(const JobSpec& spec, const IterationReport& report);
/// The gains a progress report shows for a gbest position: the tuned gains (PSO), the job's
/// own controller gains (identify, which fits the plant).
[[nodiscard]] nlohmann::json iteration_gains_to_json(const JobSpec& spec,
                                                     std::span<const double> position);

}  // namespace ehatune::wire
