#include "ehatune/core/ziegler_nichols.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "check.hpp"

namespace ehatune {

ZieglerNicholsResult ziegler_nichols_rows(double ku, double tu) {
  ZieglerNicholsResult r;
  r.found = true;
  r.ku = ku;
  r.tu = tu;
  const auto row = [](StandardGains g) { return ZieglerNicholsRow{g, to_parallel(g)}; };
  constexpr double kNoIntegral = std::numeric_limits<double>::infinity();
  r.p = row(StandardGains{0.5 * ku, kNoIntegral, 0.0});
  r.pi = row(StandardGains{0.45 * ku, tu / 1.2, 0.0});
  r.pid = row(StandardGains{0.6 * ku, tu / 2.0, tu / 8.0});
  return r;
}

double ziegler_nichols_plant_steps(const SimConfig& sim, double max_watch) {
  const double shortest = static_cast<double>(sample_count(sim));
  const double longest = std::max(shortest, std::floor(max_watch / sim.control_period + 1e-9));
  return (64.0 * shortest + 16.0 * longest) * static_cast<double>(steps_per_period(sim));
}

namespace {
struct Extremum {
  double t;
  double value;
};

/// Interior local extrema of `e`, refined by a parabola through the three samples around each.
std::vector<Extremum> extrema(std::span<const double> e, double dt) {
  std::vector<Extremum> out;
  for (std::size_t k = 1; k + 1 < e.size(); ++k) {
    const double y0 = e[k - 1];
    const double y1 = e[k];
    const double y2 = e[k + 1];
    const bool is_max = y1 > y0 && y1 >= y2;
    const bool is_min = y1 < y0 && y1 <= y2;
    if (!is_max && !is_min) continue;
    const double curvature = y0 - 2.0 * y1 + y2;
    const double offset = curvature != 0.0 ? 0.5 * (y0 - y2) / curvature : 0.0;
    out.push_back(Extremum{(static_cast<double>(k) + offset) * dt, y1 - 0.25 * (y0 - y2) * offset});
  }
  return out;
}
}  // namespace

Oscillation estimate_oscillation(std::span<const double> e, double dt) {
  // Skip the first two extrema (the step transient), then fit ln(peak-to-peak) against time.
  const std::vector<Extremum> ext = extrema(e, dt);
  Oscillation osc;
  osc.extrema = ext.size();
  constexpr std::size_t kSkip = 2;
  if (ext.size() < kSkip + 3) return osc;
  std::vector<double> ts;
  std::vector<double> logs;
  double largest = 0.0;
  for (std::size_t i = kSkip + 1; i < ext.size(); ++i)
    largest = std::max(largest, std::abs(ext[i].value - ext[i - 1].value));
  for (std::size_t i = kSkip + 1; i < ext.size(); ++i) {
    const double amplitude = std::abs(ext[i].value - ext[i - 1].value);
    if (amplitude <= 1e-9 * largest) {  // decayed into rounding noise
      osc.decayed_to_noise = true;
      break;
    }
    ts.push_back(0.5 * (ext[i].t + ext[i - 1].t));
    logs.push_back(std::log(amplitude));
  }
  if (ts.size() < 2) return osc;
  const double n = static_cast<double>(ts.size());
  double mt = 0.0;
  double ml = 0.0;
  for (std::size_t i = 0; i < ts.size(); ++i) {
    mt += ts[i];
    ml += logs[i];
  }
  mt /= n;
  ml /= n;
  double stt = 0.0;
  double stl = 0.0;
  for (std::size_t i = 0; i < ts.size(); ++i) {
    stt += (ts[i] - mt) * (ts[i] - mt);
    stl += (ts[i] - mt) * (logs[i] - ml);
  }
  osc.oscillating = true;
  osc.growth_rate = stt > 0.0 ? stl / stt : 0.0;
  // Standard error of the slope: sqrt(SSR / (n - 2) / Stt); infinite with fewer than 3 points.
  if (ts.size() > 2 && stt > 0.0) {
    double ssr = 0.0;
    for (std::size_t i = 0; i < ts.size(); ++i) {
      const double r = logs[i] - ml - osc.growth_rate * (ts[i] - mt);
      ssr += r * r;
    }
    osc.growth_rate_error = std::sqrt(ssr / (n - 2.0) / stt);
  } else {
    osc.growth_rate_error = std::numeric_limits<double>::infinity();
  }
  osc.fitted = ts.size();
  // Extrema alternate max/min: half a period apart.
  const std::size_t used = ts.size() + 1;
  const Extremum& first = ext[kSkip];
  const Extremum& last = ext[kSkip + used - 1];
  osc.period = 2.0 * (last.t - first.t) / static_cast<double>(used - 1);
  return osc;
}

namespace detail {

namespace {
/// A probe whose slope is at least this many resolutions in size and `kClearErrors` standard
/// errors from zero is classified without a longer watch: far from Ku only the sign matters.
constexpr double kClearSlope = 10.0;
constexpr double kClearErrors = 3.0;
}  // namespace

ZieglerNicholsResult search_ultimate_gain(
    const ZieglerNicholsSettings& settings,
    const std::function<ZnProbe(double, std::size_t)>& probe) {
  require(std::isfinite(settings.step_amplitude) && settings.step_amplitude != 0.0,
          "step_amplitude", settings.step_amplitude, "finite and non-zero");
  require(settings.initial_gain > 0.0 && settings.initial_gain < settings.max_gain, "initial_gain",
          settings.initial_gain, "> 0 and < max_gain = " + describe(settings.max_gain));
  require(settings.relative_tolerance > 0.0 && settings.relative_tolerance < 1.0,
          "relative_tolerance", settings.relative_tolerance, "in (0, 1)");
  require(settings.slope_resolution > 0.0 && std::isfinite(settings.slope_resolution),
          "slope_resolution", settings.slope_resolution, "finite and > 0");
  require(std::isfinite(settings.max_watch) && settings.max_watch > 0.0, "max_watch",
          settings.max_watch, "finite and > 0");
  require(std::isfinite(settings.max_plant_steps) && settings.max_plant_steps >= 0.0,
          "max_plant_steps", settings.max_plant_steps, "finite and >= 0 (0: unlimited)");
  validate(settings.sim);

  // Watches in control periods: from the job's duration, doubling, up to max_watch.
  const double tc = settings.sim.control_period;
  const std::size_t shortest = sample_count(settings.sim);
  const std::size_t longest =
      std::max(shortest, static_cast<std::size_t>(std::floor(settings.max_watch / tc + 1e-9)));
  const double steps_per_sample = static_cast<double>(steps_per_period(settings.sim));
  const auto cost = [&](std::size_t samples) {
    return static_cast<double>(samples) * steps_per_sample;
  };

  std::size_t simulations = 0;
  std::size_t steps = 0;
  // Bisection probes still to come after the current one: their shortest watches stay reserved,
  // so that a longer watch never takes the budget the bracket needs to close.
  const auto bisections = [&](double ratio) {
    std::size_t n = 0;
    for (double r = ratio; r - 1.0 > settings.relative_tolerance; r = std::sqrt(r)) ++n;
    return n;
  };
  std::size_t reserved = bisections(2.0);
  const auto fits = [&](std::size_t samples) {
    return settings.max_plant_steps == 0.0 ||
           static_cast<double>(steps) + cost(samples) +
                   static_cast<double>(reserved) * cost(shortest) <=
               settings.max_plant_steps;
  };
  struct Cancelled {};
  struct OverBudget {};
  struct Probe {
    bool sustained = false;  // the oscillation does not decay (or the loop blew up)
    Oscillation osc;
    std::size_t samples = 0;  // the watch, in control periods
  };
  const auto run = [&](double gain, std::size_t samples) {
    ZnProbe r = probe(gain, samples);
    ++simulations;
    steps += r.plant_steps;
    if (r.status == SimStatus::cancelled) throw Cancelled{};
    return r;
  };
  // One probe: watch from `samples` (at least the shortest), doubling until the slope is
  // resolved. A blow-up (divergence, stroke) is sustained at once; no extrema or a decay into
  // rounding noise needs no longer watch either.
  const auto classify = [&](double gain, std::size_t samples) {
    samples = std::clamp(samples, shortest, longest);
    while (samples > shortest && !fits(samples)) samples = std::max(samples / 2, shortest);
    if (!fits(samples)) throw OverBudget{};
    for (;;) {
      const ZnProbe r = run(gain, samples);
      if (r.status == SimStatus::diverged || r.status == SimStatus::stroke_limit) {
        return Probe{true, {}, samples};
      }
      const Oscillation osc = estimate_oscillation(r.error, tc);
      const double size = std::abs(osc.growth_rate);
      const bool clear_sign = size >= kClearSlope * settings.slope_resolution &&
                              size >= kClearErrors * osc.growth_rate_error;
      const bool resolved = osc.oscillating ? osc.growth_rate_error <= settings.slope_resolution ||
                                                  clear_sign || osc.decayed_to_noise
                                            : osc.extrema < 2 || osc.decayed_to_noise;
      const std::size_t next = std::min(2 * samples, longest);
      if (resolved || next == samples || !fits(next)) {
        return Probe{osc.oscillating && osc.growth_rate >= 0.0, osc, samples};
      }
      samples = next;
    }
  };
  const auto failure = [&](std::string message) {
    ZieglerNicholsResult r;
    r.message = std::move(message);
    r.simulations = simulations;
    r.plant_steps = steps;
    return r;
  };

  // A cancelled probe unwinds the whole search.
  try {
    // Bracket [lo, hi]: decaying at lo, sustained at hi.
    double lo = settings.initial_gain;
    double hi = settings.initial_gain;
    Probe at_hi = classify(hi, shortest);
    Probe at_lo;
    if (at_hi.sustained) {
      for (;;) {
        lo = hi / 2.0;
        if (lo < settings.initial_gain * 1e-9) {
          return failure("the loop oscillates without decay even at gain " + describe(lo));
        }
        const Probe p = classify(lo, shortest);
        if (!p.sustained) {
          at_lo = p;
          break;
        }
        hi = lo;
        at_hi = p;
      }
    } else {
      at_lo = at_hi;
      for (;;) {
        lo = hi;
        hi = lo * 2.0;
        if (hi > settings.max_gain) {
          return failure(
              "no sustained oscillation up to max_gain = " + describe(settings.max_gain) +
              " (the loop may be stable at every gain, or the run too short)");
        }
        const Probe p = classify(hi, shortest);
        if (p.sustained) {
          at_hi = p;
          break;
        }
        at_lo = p;
      }
    }
    // Bisection in log-gain. A probe inside the bracket starts at the longer watch of its ends:
    // nearer Ku the envelope changes more slowly, and one watch for both sides keeps the
    // classification consistent.
    while (hi / lo - 1.0 > settings.relative_tolerance) {
      reserved = bisections(hi / lo) - 1;
      const double mid = std::sqrt(lo * hi);
      const Probe p = classify(mid, std::max(at_lo.samples, at_hi.samples));
      if (p.sustained) {
        hi = mid;
        at_hi = p;
      } else {
        lo = mid;
        at_lo = p;
      }
    }
    Probe reported = at_hi;
    if (!reported.osc.oscillating) {
      // The smallest sustained gain blew up before it oscillated measurably; take the period at lo.
      reported = at_lo;
      if (!reported.osc.oscillating)
        return failure("no measurable oscillation near Ku = " + describe(hi));
    }
    ZieglerNicholsResult result = ziegler_nichols_rows(hi, reported.osc.period);
    result.envelope_slope = reported.osc.growth_rate;
    result.envelope_slope_resolution = reported.osc.growth_rate_error;
    result.watch_seconds = static_cast<double>(reported.samples) * tc;
    result.simulations = simulations;
    result.plant_steps = steps;
    return result;
  } catch (const Cancelled&) {
    return failure("cancelled");
  } catch (const OverBudget&) {
    return failure("the plant-step budget of " + describe(settings.max_plant_steps) +
                   " ran out before the search closed in on Ku");
  }
}

}  // namespace detail

}  // namespace ehatune
