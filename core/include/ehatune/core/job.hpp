#pragma once
/// @file job.hpp
/// A whole simulation or tuning job as plain values, and the functions that run one. The JSON
/// job-spec (spec/) reads into these types; the CLI and the service run them through here, so a
/// job means the same thing wherever it runs.

#include <cstddef>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "ehatune/core/cancel_token.hpp"
#include "ehatune/core/controller.hpp"
#include "ehatune/core/identification.hpp"
#include "ehatune/core/nelder_mead.hpp"
#include "ehatune/core/objective.hpp"
#include "ehatune/core/pso.hpp"
#include "ehatune/core/reference.hpp"
#include "ehatune/core/rig_params.hpp"
#include "ehatune/core/scenarios.hpp"
#include "ehatune/core/simulator.hpp"
#include "ehatune/core/tuning_problem.hpp"
#include "ehatune/core/ziegler_nichols.hpp"

namespace ehatune {

/// The plant of a job: the rig parameters and an optional override of the nominal model.
struct PlantSpec {
  RigParams rig{};
  std::optional<NominalModel> nominal;  ///< derived from `rig` when absent
};
/// The nominal model the SMC uses: the override, or derive_nominal(rig).
[[nodiscard]] NominalModel effective_nominal(const PlantSpec& plant);

/// The controller of a job. `gains` are what a simulation runs; a tuning job starts from them
/// for every parameter it does not tune.
struct ControllerSpec {
  ControllerType type = ControllerType::smc_pid;
  PidGains gains{1020.0, 6.8e4, 3.876};  ///< the paper's Table I ZN row, in parallel form
  SmcParams smc{};
};

enum class TuningMethod { pso, ziegler_nichols, identify };
[[nodiscard]] std::string_view to_string(TuningMethod method);

/// How to tune.
struct TunerSpec {
  TuningMethod method = TuningMethod::pso;
  PsoSettings pso{};
  std::vector<TunedDimension> dimensions = default_pid_dimensions();
  /// Initial particles, one value per tuned dimension in `dimensions` order (parameter values,
  /// not log coordinates).
  std::vector<std::vector<double>> initial;
  /// Step of the ZN experiment (method ziegler_nichols) [m]; its timing and saturation are the
  /// job's.
  double zn_step_amplitude = 1e-3;
  /// Longest watch of one ZN probe [s] (docs/model.md "Ziegler-Nichols: how long to watch");
  /// each probe watches from the job's duration, doubling until the envelope's log-slope is
  /// resolved to 0.01/s.
  double zn_max_watch = 20.0;
  /// Re-check of a PSO job's final gains at `h/10` (docs/model.md "Re-check"): a warning when
  /// `|c_fine - c| / c` exceeds this. 0: no re-check. (Constraints live in the Objective.)
  double recheck_tolerance = 1e-3;
  /// Method identify: the fitted rig parameters and their boxes (identification.hpp).
  std::vector<IdentifiedDimension> identify;
  /// Nelder-Mead polish of gbest after the swarm (nelder_mead.hpp); absent: none.
  std::optional<NelderMeadSettings> polish;
};

/// Everything a job needs. Value-initialised, it is the paper scenario (docs/model.md): step of
/// 0.01 m, 0.5 s, T_c 1e-3 s, h 1e-5 s, cost RMSE, PSO 30 x 100 over the SMC's PID surface.
struct JobSpec {
  std::string name;  ///< free label for people; no effect on the run
  PlantSpec plant{};
  ControllerSpec controller{};
  Reference reference = StepReference{0.01, 0.0};
  SimConfig simulation{};
  std::size_t trace_points = 500;  ///< decimated trace of the final run
  Objective objective{};
  TunerSpec tuner{};
  /// Method identify: the measured response (identification.hpp).
  std::optional<MeasuredData> data;
  /// Robust tuning (robust.hpp): listed plant overrides, then `uncertainty.samples` Latin
  /// hypercube draws. Neither: one plant, `plant` (today's job).
  std::vector<PlantOverrides> scenarios;
  Uncertainty uncertainty{};
};

/// Budget limits a job must stay within (the service enforces them on every request).
struct JobLimits {
  std::size_t max_particles = 1000;
  std::size_t max_iterations = 10000;
  std::size_t max_steps_per_simulation = 100'000'000;  ///< T / h
  double max_plant_steps_per_job = 5e10;               ///< particles x iterations x T / h
  std::size_t max_trace_points = 100'000;
  std::size_t max_initial_particles = 1000;
  std::size_t max_scenarios = 64;  ///< listed scenarios plus uncertainty samples
};

/// RK4 steps of one simulation of the spec, T / h.
[[nodiscard]] double plant_steps_per_simulation(const JobSpec& spec);
/// Plant steps the tuning job may take at most.
[[nodiscard]] double plant_steps_per_job(const JobSpec& spec);

/// The controller parameters a job's gains and SMC settings give on its plant.
[[nodiscard]] ControllerParams controller_params(const JobSpec& spec);

/// One closed-loop run of the spec's controller, with its trace.
struct SimulationOutcome {
  ControllerParams controller;
  SimResult result;
  Evaluation evaluation;  ///< the objective's cost of this run
};
[[nodiscard]] SimulationOutcome run_simulation(const JobSpec& spec,
                                               const std::optional<CancelToken>& cancel = {});

/// Ziegler-Nichols on the spec's plant, with the job's timing and saturation, within
/// `max_plant_steps` (default: plant_steps_per_job; a smaller budget stops the longer watches
/// from extending first).
[[nodiscard]] ZieglerNicholsResult run_ziegler_nichols(
    const JobSpec& spec, const std::optional<CancelToken>& cancel = {},
    std::optional<double> max_plant_steps = {});

/// The tuning problem the spec defines (plant, controller, reference, timing, objective, box).
[[nodiscard]] ControllerTuningProblem<EhaPlant> make_tuning_problem(const JobSpec& spec);
/// The swarm the spec defines (settings, box in optimiser coordinates, initial particles).
[[nodiscard]] ParticleSwarm make_swarm(const JobSpec& spec);

/// How a tuning job is driven.
struct TuningControl {
  std::size_t threads = 0;  ///< 0: all hardware threads
  CancelToken cancel;
  std::function<void(const IterationReport&, const SwarmState&)> on_iteration;
  std::optional<SwarmState> resume;  ///< continue from an exported swarm
  /// Seconds the job ran before `resume` was exported (earlier processes): counted against
  /// `tuner.stop.max_seconds` and in the outcome's `elapsed_seconds`.
  double elapsed_before = 0.0;
};

/// The final gains simulated again with step `h/10`: `rel = |cost_fine - cost| / cost`
/// (`|cost_fine - cost|` when cost is 0).
struct Recheck {
  double step = 0.0;       ///< h/10 [s]
  double cost = 0.0;       ///< the final run's cost at h
  double cost_fine = 0.0;  ///< the same gains' cost at h/10
  double rel = 0.0;
  double tolerance = 0.0;  ///< tuner.recheck_tolerance
  SimStatus status_fine = SimStatus::ok;
  [[nodiscard]] bool exceeded() const { return !(rel <= tolerance); }
};

struct TuningOutcome {
  TuningMethod method = TuningMethod::pso;
  StopReason stop = StopReason::iterations;
  std::vector<IterationReport> history;  ///< iterations run by this call (PSO)
  std::optional<SwarmState> swarm;       ///< final swarm (PSO)
  std::optional<ZieglerNicholsResult> ziegler_nichols;
  SimulationOutcome best;  ///< the final gains simulated again, with metrics and trace
  /// PSO with recheck_tolerance > 0, not cancelled: the final gains at h/10.
  std::optional<Recheck> recheck;
  /// Method identify: the fitted parameters, fit RMSE and residuals (`best` is the replay).
  std::optional<IdentificationOutcome> identification;
  /// A job with scenarios: the final gains on each, and their aggregate (what PSO minimised).
  std::optional<RobustOutcome> robust;
  /// A job with tuner.polish whose polish ran: its budget, use, costs and stop.
  std::optional<PolishSummary> polish;
  std::size_t evaluations = 0;
  double elapsed_seconds = 0.0;  ///< wall time of the tuning, `elapsed_before` included
};

/// Runs the tuning the spec asks for. PSO results are bit-identical for any thread count and
/// across export/resume. Throws std::invalid_argument for a spec the core cannot run.
[[nodiscard]] TuningOutcome run_tuning(const JobSpec& spec, const TuningControl& control = {});

/// Method identify: the identification problem of the spec's plant, box and data.
[[nodiscard]] IdentificationProblem make_identification_problem(const JobSpec& spec);
/// Method identify: PSO over the identification problem (bit-identical for any thread count and
/// across export/resume); `best` is the fitted rig's replay (trace: x_r the measured x_p).
[[nodiscard]] TuningOutcome run_identification(const JobSpec& spec,
                                               const TuningControl& control = {});

/// Converts a candidate in optimiser coordinates into parameter values of the tuned dimensions.
[[nodiscard]] std::vector<double> parameter_values(const ParameterMapping& mapping,
                                                   std::span<const double> x);

}  // namespace ehatune
