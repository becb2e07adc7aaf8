#pragma once
/// @file simulator.hpp
/// Closed-loop simulation under zero-order hold (docs/model.md "Closed loop"): the controller
/// samples the full plant state every `T_c`, the plant is integrated with RK4 at step `h`, `T_c/h`
/// integer.

#include <cmath>
#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "ehatune/core/cancel_token.hpp"
#include "ehatune/core/controller.hpp"
#include "ehatune/core/eha_plant.hpp"
#include "ehatune/core/metrics.hpp"
#include "ehatune/core/reference.hpp"
#include "ehatune/core/rk4.hpp"

namespace ehatune {

/// Timing of one closed-loop run.
struct SimConfig {
  double duration = 0.5;         ///< T [s]; N = T / T_c samples
  double control_period = 1e-3;  ///< T_c [s]
  double step = 1e-5;            ///< RK4 step h [s]
};

/// Throws std::invalid_argument unless duration, T_c and h are positive and finite, and T_c/h and
/// T/T_c are integers (to 1e-9 relative).
void validate(const SimConfig& config);
/// RK4 steps per control period, T_c / h.
[[nodiscard]] std::size_t steps_per_period(const SimConfig& config);
/// Control samples N = T / T_c.
[[nodiscard]] std::size_t sample_count(const SimConfig& config);

/// How a run ended. Failures are expected outcomes, not errors.
enum class SimStatus {
  ok,            ///< ran the whole duration
  diverged,      ///< the state became non-finite
  stroke_limit,  ///< |x_p| >= x_s: the piston hit an end stop
  cancelled,     ///< stopped by its CancelToken
};
[[nodiscard]] std::string_view to_string(SimStatus status);

/// One decimated trace sample.
struct TracePoint {
  double t = 0.0;    ///< [s]
  double x_r = 0.0;  ///< reference [m]
  double x_p = 0.0;  ///< piston position [m]
  double u = 0.0;    ///< saturated command [V]
  double e = 0.0;    ///< x_r - x_p [m]
};

/// What to record besides the metrics.
struct SimOptions {
  std::size_t trace_points = 0;       ///< at most this many trace samples (0: no trace)
  std::optional<CancelToken> cancel;  ///< checked every control period
};

/// Result of one closed-loop run.
struct SimResult {
  SimStatus status = SimStatus::ok;
  std::string message;          ///< why it failed, empty when ok
  double time_reached = 0.0;    ///< simulated time when it ended [s]
  std::size_t plant_steps = 0;  ///< RK4 steps taken
  Metrics metrics;              ///< over the samples taken (all N when ok)
  std::vector<TracePoint> trace;
};

/// Sample stride that keeps a trace of N samples within `max_points`.
[[nodiscard]] std::size_t trace_stride(std::size_t samples, std::size_t max_points);

/// Runs the closed loop from `plant.initial_state()`. `Plant` provides `State`, `initial_state()`,
/// `derivative(x, u)`, `position(x)`, `velocity(x)`, `acceleration(x)`, `at_stroke_limit(x)`.
/// At each sample `t_k = k T_c`: `e = x_r - x_p`, `e' = x_r' - v_p`, `e'' = x_r'' - a_p`; `u_k` is
/// computed and held over `[t_k, t_k + T_c)` while RK4 advances the plant `T_c/h` steps.
template <class Plant>
[[nodiscard]] SimResult simulate(const Plant& plant, const Controller& controller,
                                 const Reference& reference, const SimConfig& config,
                                 const SimOptions& options = {});

/// The nonlinear plant runs through the lane engine (lane_engine.hpp) as a group of one, so a
/// simulation and the same candidate inside a tuning batch share one kernel and their bits.
template <>
[[nodiscard]] SimResult simulate<EhaPlant>(const EhaPlant& plant, const Controller& controller,
                                           const Reference& reference, const SimConfig& config,
                                           const SimOptions& options);

namespace detail {
/// The scalar path: the closed loop with `plant.derivative` and rk4_step, one candidate. For
/// EhaPlant it gives the lane engine's bits (tests/test_lane_engine.cpp compares them).
template <class Plant>
[[nodiscard]] SimResult simulate_scalar(const Plant& plant, const Controller& controller,
                                        const Reference& reference, const SimConfig& config,
                                        const SimOptions& options = {});
}  // namespace detail

// ---------------------------------------------------------------------------------------------
// Implementation

namespace detail {
[[nodiscard]] std::optional<StepShape> step_shape(const Reference& reference, double initial);
}  // namespace detail

template <class Plant>
SimResult simulate(const Plant& plant, const Controller& controller, const Reference& reference,
                   const SimConfig& config, const SimOptions& options) {
  return detail::simulate_scalar(plant, controller, reference, config, options);
}

template <class Plant>
SimResult detail::simulate_scalar(const Plant& plant, const Controller& controller,
                                  const Reference& reference, const SimConfig& config,
                                  const SimOptions& options) {
  using State = typename Plant::State;
  validate(config);
  const std::size_t n_samples = sample_count(config);
  const std::size_t n_sub = steps_per_period(config);
  const double tc = config.control_period;
  const double h = config.step;

  SimResult result;
  State x = plant.initial_state();
  ControllerState cstate;
  MetricsAccumulator metrics(tc, n_samples, detail::step_shape(reference, plant.position(x)));
  const std::size_t stride = trace_stride(n_samples, options.trace_points);
  if (options.trace_points > 0) result.trace.reserve(n_samples / stride + 1);

  auto fail = [&](SimStatus status, std::string message, double t) {
    result.status = status;
    result.message = std::move(message);
    result.time_reached = t;
  };

  for (std::size_t k = 0; k < n_samples; ++k) {
    const double t = static_cast<double>(k) * tc;
    if (options.cancel && options.cancel->cancelled()) {
      fail(SimStatus::cancelled, "cancelled", t);
      break;
    }
    if (!x.allFinite()) {
      fail(SimStatus::diverged, "state became non-finite before t = " + std::to_string(t) + " s",
           t);
      break;
    }
    const ReferenceSample ref = sample(reference, t);
    const double y = plant.position(x);
    const double v = plant.velocity(x);
    const double a = plant.acceleration(x);
    const ControllerInput in{ref.r - y, ref.r1 - v, ref.r2 - a, ref.r3, v, a};
    const ControlOutput out = controller.step(in, cstate);
    metrics.add(t, y, in.e, out.u, std::abs(out.u_unsat) >= controller.params().u_max);
    if (options.trace_points > 0 && k % stride == 0) {
      result.trace.push_back(TracePoint{t, ref.r, y, out.u, in.e});
    }

    const double u = out.u;
    const auto f = [&plant, u](const State& s) -> State { return plant.derivative(s, u); };
    bool stopped = false;
    for (std::size_t j = 0; j < n_sub; ++j) {
      x = rk4_step(x, h, f);
      ++result.plant_steps;
      // One comparison catches both a NaN position and an end stop.
      if (plant.at_stroke_limit(x) || !std::isfinite(plant.position(x))) {
        const double t_hit = t + static_cast<double>(j + 1) * h;
        if (!std::isfinite(plant.position(x))) {
          fail(SimStatus::diverged,
               "piston position became non-finite at t = " + std::to_string(t_hit) + " s", t_hit);
        } else {
          fail(SimStatus::stroke_limit,
               "piston reached the end stop (|x_p| = " +
                   std::to_string(std::abs(plant.position(x))) +
                   " m) at t = " + std::to_string(t_hit) + " s",
               t_hit);
        }
        stopped = true;
        break;
      }
    }
    if (stopped) break;
    result.time_reached = t + tc;
  }
  result.metrics = metrics.finish();
  return result;
}

extern template SimResult detail::simulate_scalar<EhaPlant>(const EhaPlant&, const Controller&,
                                                            const Reference&, const SimConfig&,
                                                            const SimOptions&);

}  // namespace ehatune
