#include "ehatune/core/metrics.hpp"

#include <algorithm>
#include <cmath>

namespace ehatune {

namespace {
constexpr double kRiseLow = 0.1;
constexpr double kRiseHigh = 0.9;
constexpr double kSettlingBand = 0.02;
constexpr double kSteadyStateWindow = 0.1;

/// Time at which the linear interpolation between (t0, y0) and (t1, y1) crosses `level`.
double crossing_time(double t0, double y0, double t1, double y1, double level) {
  if (y1 == y0) return t1;
  return t0 + (t1 - t0) * (level - y0) / (y1 - y0);
}
}  // namespace

MetricsAccumulator::MetricsAccumulator(double control_period, std::size_t planned_samples,
                                       std::optional<StepShape> step)
    : control_period_(control_period), planned_samples_(planned_samples), step_(step) {
  if (step_ && step_->amplitude == step_->initial) step_.reset();  // no step to measure
}

void MetricsAccumulator::add(double t, double y, double e, double u, bool saturated) {
  if (saturated) ++saturated_;
  const double tc = control_period_;
  const double abs_e = std::abs(e);
  sum_sq_ += e * e;
  sum_abs_ += abs_e;
  sum_t_abs_ += t * abs_e;
  max_abs_ = std::max(max_abs_, abs_e);
  effort_ += u * u * tc;
  if (count_ > 0) chattering_ += std::abs(u - u_prev_);
  u_prev_ = u;

  if (step_ && t >= step_->t0) {
    const double yn = (y - step_->initial) / (step_->amplitude - step_->initial);
    const double ts = t - step_->t0;
    if (!seen_step_) {
      seen_step_ = true;
      yn_prev_ = yn;
      t_prev_ = ts;
      yn_max_ = yn;
    }
    if (!t10_ && yn >= kRiseLow) t10_ = crossing_time(t_prev_, yn_prev_, ts, yn, kRiseLow);
    if (!t90_ && yn >= kRiseHigh) t90_ = crossing_time(t_prev_, yn_prev_, ts, yn, kRiseHigh);
    yn_max_ = std::max(yn_max_, yn);
    if (std::abs(yn - 1.0) > kSettlingBand) {
      settled_since_.reset();
    } else if (!settled_since_) {
      settled_since_ = ts;
    }
    yn_prev_ = yn;
    t_prev_ = ts;
  }
  const auto window_start = static_cast<std::size_t>(
      std::floor(static_cast<double>(planned_samples_) * (1.0 - kSteadyStateWindow)));
  if (count_ >= window_start) {
    sse_sum_ += e;
    ++sse_count_;
  }
  ++count_;
}

Metrics MetricsAccumulator::finish() const {
  Metrics m;
  const double tc = control_period_;
  m.samples = count_;
  if (count_ > 0) {
    m.rmse = std::sqrt(sum_sq_ / static_cast<double>(count_));
    m.saturation_fraction = static_cast<double>(saturated_) / static_cast<double>(count_);
  }
  m.iae = sum_abs_ * tc;
  m.ise = sum_sq_ * tc;
  m.itae = sum_t_abs_ * tc;
  m.max_abs_error = max_abs_;
  m.control_effort = effort_;
  m.chattering = chattering_;
  if (step_ && seen_step_) {
    m.overshoot_pct = 100.0 * std::max(0.0, yn_max_ - 1.0);
    if (t10_ && t90_) m.rise_time = *t90_ - *t10_;
    m.settling_time = settled_since_;
    if (sse_count_ > 0) m.steady_state_error = sse_sum_ / static_cast<double>(sse_count_);
  }
  return m;
}

}  // namespace ehatune
