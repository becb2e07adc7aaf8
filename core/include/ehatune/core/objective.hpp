#pragma once
/// @file objective.hpp
/// The tuning cost: one metric or a weighted sum of metrics, with a finite penalty for failed
/// simulations that ranks below every successful run.

#include <optional>
#include <string_view>
#include <utility>
#include <vector>

#include "ehatune/core/metrics.hpp"
#include "ehatune/core/simulator.hpp"

namespace ehatune {

enum class Metric {
  rmse,
  iae,
  ise,
  itae,
  max_abs_error,
  control_effort,
  chattering,
  overshoot,
  rise_time,
  settling_time,
  steady_state_error,
  saturation_fraction,
};
[[nodiscard]] std::string_view to_string(Metric metric);
/// Parses a metric name as written by to_string(); nullopt when unknown.
[[nodiscard]] std::optional<Metric> metric_from_string(std::string_view name);
/// All metrics, in declaration order.
[[nodiscard]] const std::vector<Metric>& all_metrics();
/// True for the metrics that need a step reference.
[[nodiscard]] bool is_step_metric(Metric metric);

/// A constraint `g <= limit` (upper) or `g >= limit` (lower) on a metric's value `g`
/// (metric_value()).
struct Constraint {
  Metric metric = Metric::overshoot;
  bool upper = true;  ///< true: `max`, false: `min`
  double limit = 0.0;
};

/// Violation of one constraint (docs/model.md "Constraints"): `v = max(0, g - max) / s` (or
/// `max(0, min - g) / s`), `s = |limit|`, 1 when the limit is 0. Dimensionless, 0 when met.
[[nodiscard]] double violation(const Constraint& constraint, double value);

/// How a robust job combines the costs of its scenarios (docs/model.md "Scenarios";
/// scenarios.hpp): their mean, the worst (max), or the CVaR at `alpha`.
enum class Aggregate { mean, worst, cvar };

/// Cost `J = sum_i w_i m_i`. Default: RMSE alone (the paper's cost). `constraints` (none by
/// default) rank candidates by Deb's rules (see Evaluation::violation), the cost is unchanged.
struct Objective {
  std::vector<std::pair<Metric, double>> weights{{Metric::rmse, 1.0}};
  std::vector<Constraint> constraints;
  /// Over the scenarios of a robust job (no effect with one plant).
  Aggregate aggregate = Aggregate::mean;
  double alpha = 1.0;  ///< CVaR level in (0, 1] (cvar only)
};

/// One constraint checked on a finished run.
struct ConstraintCheck {
  Constraint constraint;
  double value = 0.0;      ///< metric_value() of the run
  double margin = 0.0;     ///< `limit - value` for max, `value - limit` for min; >= 0 when met
  double violation = 0.0;  ///< violation() of the value
};
/// Every constraint of `objective` on `metrics`, in the objective's order.
[[nodiscard]] std::vector<ConstraintCheck> check_constraints(const Objective& objective,
                                                             const Metrics& metrics,
                                                             double duration);

/// Failed runs cost `kFailurePenalty (2 - t_reached / T)`: finite, above every successful cost, and
/// lower the longer the run lasted so a swarm of failures still has a gradient.
inline constexpr double kFailurePenalty = 1e100;

/// Value of one metric for the cost. A missing rise or settling time counts as the whole
/// duration `T`; a step metric on a non-step run counts as 0 (the spec forbids that combination).
[[nodiscard]] double metric_value(Metric metric, const Metrics& metrics, double duration);

/// One evaluated candidate: its cost and how its simulation ended.
struct Evaluation {
  double cost = 0.0;
  SimStatus status = SimStatus::ok;
  std::size_t plant_steps = 0;  ///< RK4 steps its simulation took (0 for a problem without one)
  /// Sum of the constraints' violations (0: feasible, or no constraints). 0 for a failed run,
  /// which ranks by its status instead (below every successful run).
  double violation = 0.0;
};

/// Cost of a run: the objective when ok (a non-finite or penalty-sized value counts as diverged),
/// the penalty otherwise.
[[nodiscard]] Evaluation evaluate_cost(const Objective& objective, const SimResult& result,
                                       double duration);

}  // namespace ehatune
