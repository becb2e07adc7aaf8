#include "ehatune/core/objective.hpp"

#include <algorithm>
#include <array>
#include <cmath>

namespace ehatune {

namespace {
struct MetricName {
  Metric metric;
  std::string_view name;
  bool step_only;
};
constexpr std::array kMetricNames{
    MetricName{Metric::rmse, "rmse", false},
    MetricName{Metric::iae, "iae", false},
    MetricName{Metric::ise, "ise", false},
    MetricName{Metric::itae, "itae", false},
    MetricName{Metric::max_abs_error, "max_abs_error", false},
    MetricName{Metric::control_effort, "control_effort", false},
    MetricName{Metric::chattering, "chattering", false},
    MetricName{Metric::overshoot, "overshoot", true},
    MetricName{Metric::rise_time, "rise_time", true},
    MetricName{Metric::settling_time, "settling_time", true},
    MetricName{Metric::steady_state_error, "steady_state_error", true},
    MetricName{Metric::saturation_fraction, "saturation_fraction", false},
};
}  // namespace

std::string_view to_string(Metric metric) {
  for (const auto& m : kMetricNames)
    if (m.metric == metric) return m.name;
  return "unknown";
}

std::optional<Metric> metric_from_string(std::string_view name) {
  for (const auto& m : kMetricNames)
    if (m.name == name) return m.metric;
  return std::nullopt;
}

const std::vector<Metric>& all_metrics() {
  static const std::vector<Metric> all = [] {
    std::vector<Metric> v;
    for (const auto& m : kMetricNames) v.push_back(m.metric);
    return v;
  }();
  return all;
}

bool is_step_metric(Metric metric) {
  for (const auto& m : kMetricNames)
    if (m.metric == metric) return m.step_only;
  return false;
}

double metric_value(Metric metric, const Metrics& m, double duration) {
  switch (metric) {
    case Metric::rmse:
      return m.rmse;
    case Metric::iae:
      return m.iae;
    case Metric::ise:
      return m.ise;
    case Metric::itae:
      return m.itae;
    case Metric::max_abs_error:
      return m.max_abs_error;
    case Metric::control_effort:
      return m.control_effort;
    case Metric::chattering:
      return m.chattering;
    case Metric::overshoot:
      return m.overshoot_pct.value_or(0.0);
    case Metric::rise_time:
      return m.has_step_metrics() ? m.rise_time.value_or(duration) : 0.0;
    case Metric::settling_time:
      return m.has_step_metrics() ? m.settling_time.value_or(duration) : 0.0;
    case Metric::steady_state_error:
      return std::abs(m.steady_state_error.value_or(0.0));
    case Metric::saturation_fraction:
      return m.saturation_fraction;
  }
  return 0.0;
}

double violation(const Constraint& constraint, double value) {
  // v = max(0, g - max) / s  (or max(0, min - g) / s),  s = |limit| (1 when 0)
  const double scale = constraint.limit == 0.0 ? 1.0 : std::abs(constraint.limit);
  const double excess = constraint.upper ? value - constraint.limit : constraint.limit - value;
  return std::max(0.0, excess) / scale;
}

std::vector<ConstraintCheck> check_constraints(const Objective& objective, const Metrics& metrics,
                                               double duration) {
  std::vector<ConstraintCheck> out;
  for (const Constraint& c : objective.constraints) {
    const double value = metric_value(c.metric, metrics, duration);
    out.push_back(ConstraintCheck{c, value, c.upper ? c.limit - value : value - c.limit,
                                  violation(c, value)});
  }
  return out;
}

Evaluation evaluate_cost(const Objective& objective, const SimResult& result, double duration) {
  const auto penalty = [&](SimStatus status) {
    const double reached = std::clamp(result.time_reached / duration, 0.0, 1.0);
    return Evaluation{kFailurePenalty * (2.0 - reached), status, result.plant_steps};
  };
  if (result.status != SimStatus::ok) return penalty(result.status);
  double cost = 0.0;
  for (const auto& [metric, weight] : objective.weights) {
    cost += weight * metric_value(metric, result.metrics, duration);
  }
  if (!std::isfinite(cost) || cost >= kFailurePenalty) return penalty(SimStatus::diverged);
  double total_violation = 0.0;
  for (const Constraint& c : objective.constraints) {
    total_violation += violation(c, metric_value(c.metric, result.metrics, duration));
  }
  if (!std::isfinite(total_violation)) return penalty(SimStatus::diverged);
  return Evaluation{cost, SimStatus::ok, result.plant_steps, total_violation};
}

}  // namespace ehatune
