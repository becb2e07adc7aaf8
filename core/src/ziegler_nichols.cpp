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
  constexpr std::size_t kSkip = 2;
  if (ext.size() < kSkip + 3) return osc;
  std::vector<double> ts;
  std::vector<double> logs;
  double largest = 0.0;
  for (std::size_t i = kSkip + 1; i < ext.size(); ++i)
    largest = std::max(largest, std::abs(ext[i].value - ext[i - 1].value));
  for (std::size_t i = kSkip + 1; i < ext.size(); ++i) {
    const double amplitude = std::abs(ext[i].value - ext[i - 1].value);
    if (amplitude <= 1e-9 * largest) break;  // decayed into rounding noise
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
  // Extrema alternate max/min: half a period apart.
  const std::size_t used = ts.size() + 1;
  const Extremum& first = ext[kSkip];
  const Extremum& last = ext[kSkip + used - 1];
  osc.period = 2.0 * (last.t - first.t) / static_cast<double>(used - 1);
  return osc;
}

namespace detail {

ZieglerNicholsResult search_ultimate_gain(const ZieglerNicholsSettings& settings,
                                          const std::function<ZnProbe(double)>& probe) {
  require(std::isfinite(settings.step_amplitude) && settings.step_amplitude != 0.0,
          "step_amplitude", settings.step_amplitude, "finite and non-zero");
  require(settings.initial_gain > 0.0 && settings.initial_gain < settings.max_gain, "initial_gain",
          settings.initial_gain, "> 0 and < max_gain = " + describe(settings.max_gain));
  require(settings.relative_tolerance > 0.0 && settings.relative_tolerance < 1.0,
          "relative_tolerance", settings.relative_tolerance, "in (0, 1)");
  validate(settings.sim);

  std::size_t simulations = 0;
  std::size_t steps = 0;
  struct Cancelled {};
  struct Probe {
    bool sustained;  // the oscillation does not decay (or the loop blew up)
    Oscillation osc;
  };
  const auto classify = [&](double gain) {
    const ZnProbe r = probe(gain);
    ++simulations;
    steps += r.plant_steps;
    if (r.status == SimStatus::cancelled) throw Cancelled{};
    if (r.status == SimStatus::diverged || r.status == SimStatus::stroke_limit) {
      return Probe{true, {}};
    }
    const Oscillation osc = estimate_oscillation(r.error, settings.sim.control_period);
    return Probe{osc.oscillating && osc.growth_rate >= 0.0, osc};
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
    Probe at_hi = classify(hi);
    if (at_hi.sustained) {
      for (;;) {
        lo = hi / 2.0;
        if (lo < settings.initial_gain * 1e-9) {
          return failure("the loop oscillates without decay even at gain " + describe(lo));
        }
        if (!classify(lo).sustained) break;
        hi = lo;
      }
    } else {
      for (;;) {
        lo = hi;
        hi = lo * 2.0;
        if (hi > settings.max_gain) {
          return failure(
              "no sustained oscillation up to max_gain = " + describe(settings.max_gain) +
              " (the loop may be stable at every gain, or the run too short)");
        }
        at_hi = classify(hi);
        if (at_hi.sustained) break;
      }
    }
    // Bisection in log-gain.
    while (hi / lo - 1.0 > settings.relative_tolerance) {
      const double mid = std::sqrt(lo * hi);
      const Probe p = classify(mid);
      if (p.sustained) {
        hi = mid;
        at_hi = p;
      } else {
        lo = mid;
      }
    }
    if (!at_hi.osc.oscillating) {
      // The smallest sustained gain blew up before it oscillated measurably; take the period at lo.
      const ZnProbe r = probe(lo);
      ++simulations;
      steps += r.plant_steps;
      if (r.status == SimStatus::cancelled) throw Cancelled{};
      at_hi.osc = estimate_oscillation(r.error, settings.sim.control_period);
      if (!at_hi.osc.oscillating)
        return failure("no measurable oscillation near Ku = " + describe(hi));
    }
    ZieglerNicholsResult result = ziegler_nichols_rows(hi, at_hi.osc.period);
    result.envelope_slope = at_hi.osc.growth_rate;
    result.simulations = simulations;
    result.plant_steps = steps;
    return result;
  } catch (const Cancelled&) {
    return failure("cancelled");
  }
}

}  // namespace detail

}  // namespace ehatune
