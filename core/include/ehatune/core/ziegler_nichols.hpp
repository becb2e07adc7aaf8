#pragma once
/// @file ziegler_nichols.hpp
/// Closed-loop (ultimate-gain) Ziegler-Nichols on whatever plant the simulator runs: P-only
/// control on a small step; `Ku` is the smallest gain at which the oscillation no longer decays,
/// `Tu` its period. Rows (docs/model.md): P `0.5 Ku`; PI `0.45 Ku, ti = Tu/1.2`;
/// PID `0.6 Ku, ti = Tu/2, td = Tu/8`.

#include <cstddef>
#include <functional>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "ehatune/core/controller.hpp"
#include "ehatune/core/simulator.hpp"

namespace ehatune {

struct ZieglerNicholsSettings {
  double step_amplitude = 1e-3;       ///< [m] small, so the loop stays near-linear
  SimConfig sim{};                    ///< long enough for several periods of the oscillation
  double u_max = 10.0;                ///< command saturation [V]
  double initial_gain = 1.0;          ///< first gain tried while bracketing [V/m]
  double max_gain = 1e9;              ///< give up above this gain [V/m]
  double relative_tolerance = 1e-4;   ///< bisection stops when the bracket is this narrow
  std::optional<CancelToken> cancel;  ///< checked by every probe; a cancelled search is not found
};

/// A ZN row in both forms.
struct ZieglerNicholsRow {
  StandardGains standard;
  PidGains parallel;
};

struct ZieglerNicholsResult {
  bool found = false;
  std::string message;  ///< why not found
  double ku = 0.0;      ///< ultimate gain [V/m]
  double tu = 0.0;      ///< ultimate period [s]
  /// d ln(envelope)/dt fitted at the reported Ku (the probe `tu` comes from) [1/s]; >= 0 there.
  double envelope_slope = 0.0;
  ZieglerNicholsRow p, pi, pid;
  std::size_t simulations = 0;
  std::size_t plant_steps = 0;
};

/// Rows of the classic table for (Ku, Tu).
[[nodiscard]] ZieglerNicholsResult ziegler_nichols_rows(double ku, double tu);

/// Oscillation of a sampled error signal: growth rate of the peak-to-peak amplitude and period.
struct Oscillation {
  bool oscillating = false;  ///< at least three extrema after the transient
  double growth_rate = 0.0;  ///< d ln(amplitude)/dt [1/s]; < 0 decays
  double period = 0.0;       ///< [s]
};
/// Estimates the oscillation of `e` sampled every `dt` from its parabola-refined extrema: the
/// first two extrema (the step transient) are skipped, then ln(peak-to-peak) is fitted against
/// time by least squares; the period is twice the mean extremum spacing.
[[nodiscard]] Oscillation estimate_oscillation(std::span<const double> e, double dt);

namespace detail {
/// The bracketing/bisection search, with `probe(K)` running P-only control at gain K.
struct ZnProbe {
  SimStatus status;
  std::vector<double> error;
  std::size_t plant_steps;
};
[[nodiscard]] ZieglerNicholsResult search_ultimate_gain(
    const ZieglerNicholsSettings& settings, const std::function<ZnProbe(double)>& probe);
}  // namespace detail

/// Runs the experiment on `plant`.
template <class Plant>
[[nodiscard]] ZieglerNicholsResult ziegler_nichols(const Plant& plant,
                                                   const ZieglerNicholsSettings& settings) {
  const auto probe = [&](double gain) {
    ControllerParams p;
    p.type = ControllerType::pid;
    p.gains = PidGains{gain, 0.0, 0.0};
    p.u_max = settings.u_max;
    SimOptions options;
    options.trace_points = sample_count(settings.sim);
    options.cancel = settings.cancel;
    const SimResult r =
        simulate(plant, Controller(p, settings.sim.control_period),
                 StepReference{settings.step_amplitude, 0.0}, settings.sim, options);
    detail::ZnProbe out{r.status, {}, r.plant_steps};
    out.error.reserve(r.trace.size());
    for (const TracePoint& tp : r.trace) out.error.push_back(tp.e);
    return out;
  };
  return detail::search_ultimate_gain(settings, probe);
}

}  // namespace ehatune
