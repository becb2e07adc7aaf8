#pragma once
/// @file robust.hpp
/// Robust tuning (docs/model.md "Scenarios"): one candidate's cost is the aggregate of its costs
/// on every scenario plant; constraints hold in every scenario (violations summed over them).
/// The batch evaluator's groups of candidates become candidate x scenario pairs in the lane
/// engine, each lane with its own rig.

#include <cstddef>
#include <span>
#include <vector>

#include "ehatune/core/job.hpp"
#include "ehatune/core/scenarios.hpp"

namespace ehatune {

/// True when the spec lists scenarios or samples an uncertainty: a robust job.
[[nodiscard]] bool has_scenarios(const JobSpec& spec);
/// Scenarios of the job: 0 when it is not robust.
[[nodiscard]] std::size_t scenario_count(const JobSpec& spec);
/// The job's scenario list (make_scenarios() of its plant, `scenarios`, `uncertainty` and tuner
/// seed): rebuilt identically from the spec wherever and whenever the job runs.
[[nodiscard]] std::vector<Scenario> job_scenarios(const JobSpec& spec);
/// The one-plant job of scenario `s`: its rig as `plant`, the SMC's nominal model pinned to the
/// scenario's, no scenarios. run_simulation() of it is the scenario's run.
[[nodiscard]] JobSpec scenario_job(const JobSpec& spec, const Scenario& s);

/// The tuning problem over several plants. Immutable and thread-safe.
class RobustTuningProblem final : public Problem {
 public:
  /// `base` is the controller on the nominal plant; on scenario s it runs with the scenario's
  /// nominal model and command saturation. Throws std::invalid_argument for no scenarios or an
  /// alpha outside (0, 1].
  RobustTuningProblem(std::vector<Scenario> scenarios, ControllerParams base, Reference reference,
                      SimConfig sim, Objective objective, ParameterMapping mapping);

  [[nodiscard]] std::size_t dimension() const override { return mapping_.size(); }
  /// The aggregate of evaluate_scenarios(x) (combine()).
  [[nodiscard]] Evaluation evaluate(std::span<const double> x) const override;
  /// Candidates x scenarios in the lane engine: the same bits as evaluate() of each candidate.
  void evaluate_batch(std::span<const double> xs, std::span<Evaluation> out,
                      const CancelToken& cancel) const override;
  /// Candidates per batch whose pairs fill whole lane groups: `w / gcd(w, S)` for lane group
  /// width `w` and S scenarios.
  [[nodiscard]] std::size_t preferred_batch() const override;

  /// Candidate `x` on each scenario, in scenario order (scalar path).
  [[nodiscard]] std::vector<Evaluation> evaluate_scenarios(std::span<const double> x) const;
  /// Candidate `x` on scenario `s`.
  [[nodiscard]] SimResult simulate_scenario(std::span<const double> x, std::size_t s,
                                            const SimOptions& options = {}) const;
  /// One candidate's evaluation from its scenarios': cost = aggregate_costs() of their costs,
  /// status ok only when every run is (else the first failure's), violation and plant steps
  /// summed in scenario order.
  [[nodiscard]] Evaluation combine(std::span<const Evaluation> per_scenario) const;

  /// The final gains `params` (on the nominal plant) on every scenario, with constraint checks.
  [[nodiscard]] RobustOutcome outcome(const ControllerParams& params) const;

  [[nodiscard]] const std::vector<Scenario>& scenarios() const { return scenarios_; }
  [[nodiscard]] const ParameterMapping& mapping() const { return mapping_; }
  [[nodiscard]] const ControllerParams& base() const { return base_; }
  [[nodiscard]] const Objective& objective() const { return objective_; }

 private:
  /// `params` (of the nominal plant) as they run on scenario s.
  [[nodiscard]] ControllerParams on_scenario(const ControllerParams& params, std::size_t s) const;

  std::vector<Scenario> scenarios_;
  std::vector<EhaPlant> plants_;
  ControllerParams base_;
  Reference reference_;
  SimConfig sim_;
  Objective objective_;
  ParameterMapping mapping_;
};

/// The robust problem of a spec with scenarios (throws std::invalid_argument without).
[[nodiscard]] RobustTuningProblem make_robust_problem(const JobSpec& spec);

}  // namespace ehatune
