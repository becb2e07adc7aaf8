#pragma once
/// @file ziegler_nichols.hpp
/// Closed-loop (ultimate-gain) Ziegler-Nichols on whatever plant the simulator runs: P-only
/// control on a small step; `Ku` is the smallest gain at which the oscillation no longer decays,
/// `Tu` its period. Rows (docs/model.md): P `0.5 Ku`; PI `0.45 Ku, ti = Tu/1.2`;
/// PID `0.6 Ku, ti = Tu/2, td = Tu/8`.

#include <cstddef>
#include <functional>
#include <limits>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "ehatune/core/controller.hpp"
#include "ehatune/core/simulator.hpp"

namespace ehatune {

struct ZieglerNicholsSettings {
  double step_amplitude = 1e-3;  ///< [m] small, so the loop stays near-linear
  /// Timing of each probe; `sim.duration` is the shortest watch (docs/model.md "Ziegler-Nichols:
  /// how long to watch").
  SimConfig sim{};
  double u_max = 10.0;               ///< command saturation [V]
  double initial_gain = 1.0;         ///< first gain tried while bracketing [V/m]
  double max_gain = 1e9;             ///< give up above this gain [V/m]
  double relative_tolerance = 1e-4;  ///< bisection stops when the bracket is this narrow
  /// A probe's watch doubles from `sim.duration` until the envelope's log-slope has a standard
  /// error <= this [1/s] (MODEL.md: 0.01 per second) or the watch reaches `max_watch`.
  double slope_resolution = 0.01;
  /// Longest watch of one probe [s]; at most `sim.duration` means every probe watches
  /// `sim.duration` only.
  double max_watch = 20.0;
  /// Plant steps the whole search may take (0: unlimited). A watch is not extended (and a
  /// bisection probe not started at a longer watch) past it; a probe whose shortest watch does
  /// not fit ends the search, not found.
  double max_plant_steps = 0.0;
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
  /// Standard error of `envelope_slope` [1/s]: <= `slope_resolution` unless the watch hit
  /// `max_watch` or the step budget first (infinite when the fit had fewer than 3 points).
  double envelope_slope_resolution = 0.0;
  double watch_seconds = 0.0;  ///< how long that probe watched the oscillation [s]
  ZieglerNicholsRow p, pi, pid;
  std::size_t simulations = 0;
  std::size_t plant_steps = 0;
};

/// The plant-step budget of a ZN job (`plant_steps_per_job`): 64 runs of the shortest watch
/// `sim.duration` (bracketing and bisection take at most about 45 probes) plus 16 runs of the
/// longest, `max(sim.duration, max_watch)` (the probes near Ku that watch longer).
[[nodiscard]] double ziegler_nichols_plant_steps(const SimConfig& sim, double max_watch);

/// Rows of the classic table for (Ku, Tu).
[[nodiscard]] ZieglerNicholsResult ziegler_nichols_rows(double ku, double tu);

/// Oscillation of a sampled error signal: growth rate of the peak-to-peak amplitude and period.
struct Oscillation {
  bool oscillating = false;  ///< at least three extrema after the transient
  double growth_rate = 0.0;  ///< d ln(amplitude)/dt [1/s]; < 0 decays
  double period = 0.0;       ///< [s]
  /// Standard error of `growth_rate`, `sqrt(SSR / (n - 2) / sum (t_i - mean t)^2)` over the n
  /// fitted amplitudes [1/s]; infinite below 3 points.
  double growth_rate_error = std::numeric_limits<double>::infinity();
  std::size_t extrema = 0;  ///< interior extrema found (transient included)
  std::size_t fitted = 0;   ///< peak-to-peak amplitudes in the fit
  /// The amplitude fell to rounding noise (1e-9 of its largest) and the fit stopped there: a
  /// decay, however few points the fit has.
  bool decayed_to_noise = false;
};
/// Estimates the oscillation of `e` sampled every `dt` from its parabola-refined extrema: the
/// first two extrema (the step transient) are skipped, then ln(peak-to-peak) is fitted against
/// time by least squares (with the slope's standard error); the period is twice the mean extremum
/// spacing.
[[nodiscard]] Oscillation estimate_oscillation(std::span<const double> e, double dt);

namespace detail {
/// The bracketing/bisection search, with `probe(K, n)` running P-only control at gain K for n
/// control periods (`settings.sim` otherwise).
struct ZnProbe {
  SimStatus status;
  std::vector<double> error;
  std::size_t plant_steps;
};
[[nodiscard]] ZieglerNicholsResult search_ultimate_gain(
    const ZieglerNicholsSettings& settings,
    const std::function<ZnProbe(double, std::size_t)>& probe);
}  // namespace detail

/// Runs the experiment on `plant`.
template <class Plant>
[[nodiscard]] ZieglerNicholsResult ziegler_nichols(const Plant& plant,
                                                   const ZieglerNicholsSettings& settings) {
  const auto probe = [&](double gain, std::size_t samples) {
    ControllerParams p;
    p.type = ControllerType::pid;
    p.gains = PidGains{gain, 0.0, 0.0};
    p.u_max = settings.u_max;
    SimConfig sim = settings.sim;
    sim.duration = static_cast<double>(samples) * sim.control_period;
    SimOptions options;
    options.trace_points = samples;
    options.cancel = settings.cancel;
    const SimResult r = simulate(plant, Controller(p, sim.control_period),
                                 StepReference{settings.step_amplitude, 0.0}, sim, options);
    detail::ZnProbe out{r.status, {}, r.plant_steps};
    out.error.reserve(r.trace.size());
    for (const TracePoint& tp : r.trace) out.error.push_back(tp.e);
    return out;
  };
  return detail::search_ultimate_gain(settings, probe);
}

}  // namespace ehatune
