#pragma once
/// @file metrics.hpp
/// Tracking metrics of docs/model.md, accumulated sample by sample on the control samples
/// `k = 0 .. N-1` with `e_k` measured before `u_k` acts.

#include <cstddef>
#include <optional>

namespace ehatune {

/// All metrics of one closed-loop run. Step metrics are present only for a step reference; rise
/// and settling times are absent when the response never gets there within the run.
struct Metrics {
  double rmse = 0.0;                         ///< sqrt(mean e_k^2) [m]
  double iae = 0.0;                          ///< sum |e_k| T_c [m s]
  double ise = 0.0;                          ///< sum e_k^2 T_c [m^2 s]
  double itae = 0.0;                         ///< sum t_k |e_k| T_c [m s^2]
  double max_abs_error = 0.0;                ///< max |e_k| [m]
  double control_effort = 0.0;               ///< sum u_k^2 T_c [V^2 s]
  double chattering = 0.0;                   ///< sum |u_k - u_(k-1)| [V] (from k = 1)
  double saturation_fraction = 0.0;          ///< share of samples with |u_unsat| >= u_max [-]
  std::size_t samples = 0;                   ///< N, the samples taken
  std::optional<double> overshoot_pct;       ///< 100 max(0, (y_max - A)/(A - y_0)), step only
  std::optional<double> rise_time;           ///< 10 % -> 90 % of the step [s], interpolated
  std::optional<double> settling_time;       ///< last entry into the 2 % band, from t0 [s]
  std::optional<double> steady_state_error;  ///< mean e_k over the last 10 % of samples [m]

  /// True for a step reference (overshoot, rise, settling and steady-state error are defined).
  [[nodiscard]] bool has_step_metrics() const { return overshoot_pct.has_value(); }
};

/// Step description the accumulator needs for the step metrics.
struct StepShape {
  double initial = 0.0;    ///< output before the step [m]
  double amplitude = 0.0;  ///< step target [m]
  double t0 = 0.0;         ///< step time [s]
};

/// Incremental accumulation: `add()` once per control sample, then `finish()`.
class MetricsAccumulator {
 public:
  /// `planned_samples` is N (used for the steady-state window); `step` enables step metrics.
  MetricsAccumulator(double control_period, std::size_t planned_samples,
                     std::optional<StepShape> step);

  /// Sample at `t` [s]: output `y` [m], error `e` [m], command `u` [V]; `saturated` when the
  /// unsaturated command had `|u| >= u_max`.
  void add(double t, double y, double e, double u, bool saturated = false);

  [[nodiscard]] Metrics finish() const;

 private:
  double control_period_;
  std::size_t planned_samples_;
  std::optional<StepShape> step_;
  std::size_t count_ = 0;
  std::size_t saturated_ = 0;
  double sum_sq_ = 0.0, sum_abs_ = 0.0, sum_t_abs_ = 0.0, max_abs_ = 0.0;
  double effort_ = 0.0, chattering_ = 0.0, u_prev_ = 0.0;
  // step tracking, in normalised output yn = (y - initial)/(amplitude - initial)
  double yn_prev_ = 0.0, t_prev_ = 0.0, yn_max_ = 0.0;
  bool seen_step_ = false;
  std::optional<double> t10_, t90_;
  std::optional<double> settled_since_;
  double sse_sum_ = 0.0;
  std::size_t sse_count_ = 0;
};

}  // namespace ehatune
