#include "ehatune/core/simulator.hpp"

#include <cmath>

#include "check.hpp"

namespace ehatune {

using detail::require;

namespace {
/// `ratio` rounded, when it is an integer to 1e-9 relative; 0 otherwise.
std::size_t integer_ratio(double ratio) {
  const double rounded = std::round(ratio);
  if (rounded < 1.0 || std::abs(ratio - rounded) > 1e-9 * rounded) return 0;
  return static_cast<std::size_t>(rounded);
}
}  // namespace

void validate(const SimConfig& c) {
  require(std::isfinite(c.duration) && c.duration > 0.0, "duration", c.duration, "finite and > 0");
  require(std::isfinite(c.control_period) && c.control_period > 0.0, "control_period",
          c.control_period, "finite and > 0");
  require(std::isfinite(c.step) && c.step > 0.0, "step", c.step, "finite and > 0");
  require(integer_ratio(c.control_period / c.step) > 0, "control_period / step",
          c.control_period / c.step, "a positive integer");
  require(integer_ratio(c.duration / c.control_period) > 0, "duration / control_period",
          c.duration / c.control_period, "a positive integer");
}

std::size_t steps_per_period(const SimConfig& c) {
  return integer_ratio(c.control_period / c.step);
}

std::size_t sample_count(const SimConfig& c) {
  return integer_ratio(c.duration / c.control_period);
}

std::size_t trace_stride(std::size_t samples, std::size_t max_points) {
  if (max_points == 0 || samples <= max_points) return 1;
  return (samples + max_points - 1) / max_points;
}

std::string_view to_string(SimStatus status) {
  switch (status) {
    case SimStatus::ok:
      return "ok";
    case SimStatus::diverged:
      return "diverged";
    case SimStatus::stroke_limit:
      return "stroke_limit";
    case SimStatus::cancelled:
      return "cancelled";
  }
  return "unknown";
}

namespace detail {
std::optional<StepShape> step_shape(const Reference& reference, double initial) {
  if (const auto* step = std::get_if<StepReference>(&reference)) {
    return StepShape{initial, step->amplitude, step->t0};
  }
  return std::nullopt;
}
}  // namespace detail

template SimResult detail::simulate_scalar<EhaPlant>(const EhaPlant&, const Controller&,
                                                     const Reference&, const SimConfig&,
                                                     const SimOptions&);

}  // namespace ehatune
