#include "ehatune/core/scenarios.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <numeric>
#include <stdexcept>

#include "check.hpp"
#include "ehatune/core/rng.hpp"

namespace ehatune {

using detail::describe;
using detail::require;

namespace {
constexpr std::array<std::string_view, 3> kAggregateNames{"mean", "worst", "cvar"};

constexpr std::array kRigParameters{
    RigParameter{"Ps", &RigParams::Ps},       RigParameter{"Pr", &RigParams::Pr},
    RigParameter{"beta", &RigParams::beta},   RigParameter{"A", &RigParams::A},
    RigParameter{"x_s", &RigParams::x_s},     RigParameter{"V_line", &RigParams::V_line},
    RigParameter{"M", &RigParams::M},         RigParameter{"B", &RigParams::B},
    RigParameter{"K_s", &RigParams::K_s},     RigParameter{"w_n", &RigParams::w_n},
    RigParameter{"zeta", &RigParams::zeta},   RigParameter{"K_v", &RigParams::K_v},
    RigParameter{"u_max", &RigParams::u_max}, RigParameter{"C_i", &RigParams::C_i},
    RigParameter{"C_e", &RigParams::C_e},     RigParameter{"delta", &RigParams::delta},
    RigParameter{"F_c", &RigParams::F_c},     RigParameter{"F_s", &RigParams::F_s},
    RigParameter{"v_s", &RigParams::v_s},     RigParameter{"v_t", &RigParams::v_t},
};

const RigParameter& rig_parameter(const std::string& name, const std::string& where) {
  const RigParameter* p = find_rig_parameter(name);
  if (p == nullptr) {
    throw std::invalid_argument(where + ": unknown rig parameter \"" + name + "\"");
  }
  return *p;
}

/// `rig` validated, the message prefixed with the scenario.
void validate_scenario(const RigParams& rig, std::size_t index) {
  try {
    validate(rig);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument("scenario " + std::to_string(index) + ": " + e.what());
  }
}
}  // namespace

std::string_view to_string(Aggregate aggregate) {
  const auto i = static_cast<std::size_t>(aggregate);
  return i < kAggregateNames.size() ? kAggregateNames[i] : std::string_view("unknown");
}

std::optional<Aggregate> aggregate_from_string(std::string_view name) {
  for (std::size_t i = 0; i < kAggregateNames.size(); ++i)
    if (kAggregateNames[i] == name) return static_cast<Aggregate>(i);
  return std::nullopt;
}

std::string_view to_string(ScenarioSource source) {
  return source == ScenarioSource::list ? "list" : "uncertainty";
}

std::span<const RigParameter> rig_parameters() {
  return kRigParameters;
}

const RigParameter* find_rig_parameter(std::string_view name) {
  for (const RigParameter& p : kRigParameters)
    if (p.name == name) return &p;
  return nullptr;
}

std::vector<std::vector<double>> latin_hypercube(std::span<const UncertainParameter> ranges,
                                                 std::size_t samples, std::uint64_t seed) {
  for (const UncertainParameter& r : ranges) {
    if (!(std::isfinite(r.lower) && std::isfinite(r.upper) && r.lower < r.upper)) {
      std::string what = "uncertainty range of ";
      what.append(r.parameter);
      std::string range = "[";
      range.append(describe(r.lower)).append(", ").append(describe(r.upper)).append("]");
      require(false, what, range, "finite with lower < upper");
    }
  }
  std::vector<std::vector<double>> points(samples, std::vector<double>(ranges.size(), 0.0));
  if (samples == 0) return points;
  Rng rng(seed, kScenarioStream);
  const double strata = static_cast<double>(samples);
  std::vector<std::size_t> pi(samples);
  for (std::size_t d = 0; d < ranges.size(); ++d) {
    std::iota(pi.begin(), pi.end(), std::size_t{0});
    // Fisher-Yates: swap element i with j = floor(u (i + 1)), j in [0, i].
    for (std::size_t i = samples - 1; i > 0; --i) {
      const auto j =
          std::min(i, static_cast<std::size_t>(rng.uniform() * static_cast<double>(i + 1)));
      std::swap(pi[i], pi[j]);
    }
    const double lo = ranges[d].lower;
    const double span = ranges[d].upper - ranges[d].lower;
    for (std::size_t k = 0; k < samples; ++k) {
      const double u = rng.uniform();
      // lower + (upper - lower) (pi(k) + u_k) / S, kept inside the range against rounding.
      const double v = lo + span * ((static_cast<double>(pi[k]) + u) / strata);
      points[k][d] = std::clamp(v, ranges[d].lower, ranges[d].upper);
    }
  }
  return points;
}

std::vector<Scenario> make_scenarios(const RigParams& base, const NominalModel& base_nominal,
                                     std::span<const PlantOverrides> listed,
                                     const Uncertainty& uncertainty, std::uint64_t seed) {
  std::vector<Scenario> out;
  out.reserve(listed.size() + uncertainty.samples);
  for (const PlantOverrides& o : listed) {
    Scenario s;
    s.index = out.size();
    s.source = ScenarioSource::list;
    s.overrides = o.rig;
    s.rig = base;
    for (const RigOverride& r : o.rig) {
      s.rig.*rig_parameter(r.parameter, "scenario " + std::to_string(s.index)).member = r.value;
    }
    validate_scenario(s.rig, s.index);
    s.nominal = o.nominal ? *o.nominal : base_nominal;
    s.nominal_given = o.nominal.has_value();
    out.push_back(std::move(s));
  }
  const auto points = latin_hypercube(uncertainty.ranges, uncertainty.samples, seed);
  for (const std::vector<double>& point : points) {
    Scenario s;
    s.index = out.size();
    s.source = ScenarioSource::uncertainty;
    s.rig = base;
    for (std::size_t d = 0; d < point.size(); ++d) {
      const UncertainParameter& r = uncertainty.ranges[d];
      s.rig.*rig_parameter(r.parameter, "uncertainty").member = point[d];
      s.overrides.push_back(RigOverride{r.parameter, point[d]});
    }
    validate_scenario(s.rig, s.index);
    s.nominal = base_nominal;
    out.push_back(std::move(s));
  }
  return out;
}

std::size_t cvar_count(std::size_t scenarios, double alpha) {
  require(alpha > 0.0 && alpha <= 1.0, "cvar alpha", alpha, "in (0, 1]");
  const double a_s = alpha * static_cast<double>(scenarios);
  const double nearest = std::round(a_s);
  // ceil(alpha S); a product within 1e-12 relative of an integer counts as that integer, so
  // 0.3 x 10 (3.0000000000000004 in doubles) takes the 3 largest, not 4.
  const double k =
      std::abs(a_s - nearest) <= 1e-12 * std::max(1.0, nearest) ? nearest : std::ceil(a_s);
  return std::clamp<std::size_t>(static_cast<std::size_t>(k), 1,
                                 std::max<std::size_t>(1, scenarios));
}

double aggregate_costs(std::span<const double> costs, Aggregate aggregate, double alpha) {
  require(!costs.empty(), "scenario costs", costs.size(), "at least one");
  switch (aggregate) {
    case Aggregate::mean: {
      double sum = 0.0;
      for (double c : costs) sum += c;
      return sum / static_cast<double>(costs.size());
    }
    case Aggregate::worst:
      return *std::max_element(costs.begin(), costs.end());
    case Aggregate::cvar: {
      const std::size_t k = cvar_count(costs.size(), alpha);
      std::vector<double> sorted(costs.begin(), costs.end());
      std::sort(sorted.begin(), sorted.end(), std::greater<>());
      double sum = 0.0;
      for (std::size_t i = 0; i < k; ++i) sum += sorted[i];
      return sum / static_cast<double>(k);
    }
  }
  throw std::invalid_argument("aggregate = " + describe(static_cast<int>(aggregate)) +
                              ", expected mean, worst or cvar");
}

}  // namespace ehatune
