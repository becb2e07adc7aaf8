#include "scenarios_json.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <variant>
#include <vector>

#include "ehatune/core/robust.hpp"
#include "ehatune/wire/result_json.hpp"

namespace ehatune::wire::detail {

using nlohmann::json;

namespace {

/// Rig parameters that may be 0 (the others must be > 0), as `plant` checks them.
bool may_be_zero(std::string_view name) {
  constexpr std::string_view kNonNegative[] = {"Pr", "B", "K_s", "C_i", "C_e", "F_c", "F_s"};
  return std::find(std::begin(kNonNegative), std::end(kNonNegative), name) !=
         std::end(kNonNegative);
}

std::string known_parameters() {
  std::string known;
  for (const RigParameter& p : rig_parameters()) {
    known += (known.empty() ? "" : ", ") + std::string(p.name);
  }
  return known;
}

const RigParameter& parameter_named(const std::string& name, const std::string& path) {
  const RigParameter* p = find_rig_parameter(name);
  if (p == nullptr) {
    fail("invalid_value", path,
         "unknown plant parameter \"" + name + "\" (known: " + known_parameters() + ")");
  }
  return *p;
}

void check_value(std::string_view name, double v, const std::string& path) {
  if (may_be_zero(name) && !(v >= 0.0)) {
    fail("out_of_range", path, "expected a number >= 0, got " + format_number(v));
  }
  if (!may_be_zero(name) && !(v > 0.0)) {
    fail("out_of_range", path, "expected a number > 0, got " + format_number(v));
  }
}

/// Position of a parameter in the canonical (RigParams) order.
std::size_t order_of(const std::string& name) {
  const auto all = rig_parameters();
  for (std::size_t i = 0; i < all.size(); ++i)
    if (all[i].name == name) return i;
  return all.size();
}

PlantOverrides read_overrides(const json& j, const std::string& path) {
  ObjectReader r(j, path);
  PlantOverrides o;
  for (const auto& [name, value] : j.items()) {
    if (name == "nominal") continue;
    const std::string at = r.child(name);
    const RigParameter& p = parameter_named(name, at);
    const double v = r.number(name, 0.0);
    check_value(p.name, v, at);
    o.rig.push_back(RigOverride{name, v});
  }
  std::sort(o.rig.begin(), o.rig.end(), [](const RigOverride& a, const RigOverride& b) {
    return order_of(a.parameter) < order_of(b.parameter);
  });
  if (const json* n = r.get("nominal"); n && !n->is_null()) {
    ObjectReader nr(*n, r.child("nominal"));
    // Keys not given keep the nominal rig's model (derived or the plant's override), filled in
    // by check_scenarios' caller: here only the given ones are known, so all three are needed.
    NominalModel m;
    for (const char* key : {"a", "b", "c"}) {
      if (!nr.has(key)) fail("missing_key", nr.child(key), "a scenario's nominal gives a, b and c");
    }
    m.a = nr.number("a", 0.0);
    m.b = nr.number("b", 0.0);
    m.c = nr.number("c", 0.0);
    if (m.c == 0.0) fail("invalid_value", nr.child("c"), "must be non-zero (u_eq divides by c)");
    nr.finish();
    o.nominal = m;
  }
  r.finish();
  return o;
}

Uncertainty read_uncertainty(const json& j, const std::string& path, const JobLimits& limits) {
  ObjectReader r(j, path);
  Uncertainty u;
  for (const auto& [name, value] : j.items()) {
    if (name == "samples") continue;
    const std::string at = r.child(name);
    const RigParameter& p = parameter_named(name, at);
    const json* range = r.get(name);
    if (!range->is_array()) fail("wrong_type", at, "expected [lo, hi], got " + type_name(*range));
    if (range->size() != 2) {
      fail("invalid_value", at,
           "expected [lo, hi], got " + std::to_string(range->size()) + " values");
    }
    const double lo = as_number((*range)[0], at + "/0");
    const double hi = as_number((*range)[1], at + "/1");
    check_value(p.name, lo, at + "/0");
    if (!(lo < hi)) {
      fail("invalid_value", at + "/1",
           "upper end must exceed the lower end " + format_number(lo) + ", got " +
               format_number(hi));
    }
    u.ranges.push_back(UncertainParameter{name, lo, hi});
  }
  std::sort(u.ranges.begin(), u.ranges.end(),
            [](const UncertainParameter& a, const UncertainParameter& b) {
              return order_of(a.parameter) < order_of(b.parameter);
            });
  if (!r.has("samples")) {
    fail("missing_key", r.child("samples"), "give the number of Latin hypercube samples S");
  }
  u.samples = r.integer("samples", 0, 1, limits.max_scenarios);
  if (u.ranges.empty()) {
    fail("invalid_value", path, "needs at least one parameter range {PARAM: [lo, hi]}");
  }
  r.finish();
  return u;
}

json overrides_to_json(const std::vector<RigOverride>& rig) {
  json out = json::object();
  for (const RigOverride& o : rig) out[o.parameter] = o.value;
  return out;
}

json nominal_to_json(const NominalModel& n) {
  return json{{"a", n.a}, {"b", n.b}, {"c", n.c}};
}

json constraints_to_json(const std::vector<ConstraintCheck>& checks) {
  json constraints = json::object();
  for (const ConstraintCheck& c : checks) {
    constraints[std::string(to_string(c.constraint.metric))][c.constraint.upper ? "max" : "min"] =
        json{{"value", c.value},
             {"limit", c.constraint.limit},
             {"margin", c.margin},
             {"violation", c.violation}};
  }
  return constraints;
}

}  // namespace

void read_aggregate(ObjectReader& r, Objective& o) {
  const std::string name = r.string("aggregate", std::string(to_string(o.aggregate)));
  const auto aggregate = aggregate_from_string(name);
  if (!aggregate) {
    fail("invalid_value", r.child("aggregate"),
         "unknown aggregate \"" + name + "\" (known: mean, worst, cvar)");
  }
  o.aggregate = *aggregate;
  if (o.aggregate == Aggregate::cvar) {
    if (!r.has("alpha")) {
      fail("missing_key", r.child("alpha"),
           "aggregate cvar needs alpha in (0, 1]: the mean of the ceil(alpha S) largest costs");
    }
    o.alpha = r.number("alpha", o.alpha);
    if (!(o.alpha > 0.0 && o.alpha <= 1.0)) {
      fail("out_of_range", r.child("alpha"),
           "expected a number in (0, 1], got " + format_number(o.alpha));
    }
  } else if (r.has("alpha")) {
    (void)r.get("alpha");
    fail("invalid_value", r.child("alpha"), "alpha is the level of aggregate \"cvar\" only");
  }
}

void read_scenarios(ObjectReader& root, JobSpec& spec, const JobLimits& limits) {
  if (const json* list = root.get("scenarios")) {
    const std::string path = root.child("scenarios");
    if (!list->is_array()) fail("wrong_type", path, "expected an array, got " + type_name(*list));
    if (list->size() > limits.max_scenarios) {
      fail("over_limit", path,
           "at most " + std::to_string(limits.max_scenarios) + " scenarios, got " +
               std::to_string(list->size()));
    }
    for (std::size_t i = 0; i < list->size(); ++i) {
      spec.scenarios.push_back(read_overrides((*list)[i], path + "/" + std::to_string(i)));
    }
  }
  if (const json* u = root.get("uncertainty")) {
    spec.uncertainty = read_uncertainty(*u, root.child("uncertainty"), limits);
  }
}

void check_scenarios(const JobSpec& spec, const JobLimits& limits) {
  if (!has_scenarios(spec)) return;
  const std::string where = spec.scenarios.empty() ? "/uncertainty" : "/scenarios";
  if (spec.tuner.method != TuningMethod::pso) {
    fail("invalid_value", where,
         "scenarios are tuned over by PSO: tuner.method must be \"pso\", got \"" +
             std::string(to_string(spec.tuner.method)) + "\"");
  }
  if (scenario_count(spec) > limits.max_scenarios) {
    fail("over_limit", "/uncertainty/samples",
         std::to_string(spec.scenarios.size()) + " listed scenarios + " +
             std::to_string(spec.uncertainty.samples) + " samples exceeds the limit of " +
             std::to_string(limits.max_scenarios) + " scenarios");
  }
  // Pr < Ps on every listed plant; over the ranges on every corner of the box.
  for (std::size_t i = 0; i < spec.scenarios.size(); ++i) {
    RigParams rig = spec.plant.rig;
    for (const RigOverride& o : spec.scenarios[i].rig)
      rig.*find_rig_parameter(o.parameter)->member = o.value;
    if (!(rig.Pr < rig.Ps)) {
      fail("invalid_value", "/scenarios/" + std::to_string(i),
           "return pressure Pr = " + format_number(rig.Pr) +
               " must be below the supply pressure Ps = " + format_number(rig.Ps));
    }
    if (const auto* step = std::get_if<StepReference>(&spec.reference)) {
      if (!(std::abs(step->amplitude) < rig.x_s)) {
        fail("out_of_range", "/scenarios/" + std::to_string(i) + "/x_s",
             "the reference amplitude " + format_number(step->amplitude) +
                 " m must stay within the half stroke, got " + format_number(rig.x_s));
      }
    } else if (const auto* sine = std::get_if<SineReference>(&spec.reference)) {
      if (!(std::abs(sine->amplitude) < rig.x_s)) {
        fail("out_of_range", "/scenarios/" + std::to_string(i) + "/x_s",
             "the reference amplitude " + format_number(sine->amplitude) +
                 " m must stay within the half stroke, got " + format_number(rig.x_s));
      }
    }
  }
  if (spec.uncertainty.samples > 0) {
    RigParams low = spec.plant.rig;  // the smallest Ps and x_s, the largest Pr the box allows
    for (const UncertainParameter& r : spec.uncertainty.ranges) {
      if (r.parameter == "Ps" || r.parameter == "x_s")
        low.*find_rig_parameter(r.parameter)->member = r.lower;
      if (r.parameter == "Pr") low.Pr = r.upper;
    }
    if (!(low.Pr < low.Ps)) {
      fail("invalid_value", "/uncertainty/Pr",
           "the return pressure range must stay below the supply pressure: Pr up to " +
               format_number(low.Pr) + ", Ps down to " + format_number(low.Ps));
    }
    double amplitude = 0.0;
    if (const auto* step = std::get_if<StepReference>(&spec.reference)) amplitude = step->amplitude;
    if (const auto* sine = std::get_if<SineReference>(&spec.reference)) amplitude = sine->amplitude;
    if (!(std::abs(amplitude) < low.x_s)) {
      fail("out_of_range", "/uncertainty/x_s/0",
           "the reference amplitude " + format_number(amplitude) +
               " m must stay within the half stroke, got " + format_number(low.x_s));
    }
  }
  try {
    (void)job_scenarios(spec);
  } catch (const std::invalid_argument& e) {
    fail("invalid_value", where, e.what());
  }
}

void write_scenarios(const JobSpec& spec, json& document) {
  if (!has_scenarios(spec) && spec.objective.aggregate == Aggregate::mean) return;
  json& objective = document["objective"];
  objective["aggregate"] = to_string(spec.objective.aggregate);
  if (spec.objective.aggregate == Aggregate::cvar) objective["alpha"] = spec.objective.alpha;
  if (!spec.scenarios.empty()) {
    json list = json::array();
    for (const PlantOverrides& o : spec.scenarios) {
      json s = overrides_to_json(o.rig);
      if (o.nominal) s["nominal"] = nominal_to_json(*o.nominal);
      list.push_back(std::move(s));
    }
    document["scenarios"] = std::move(list);
  }
  if (spec.uncertainty.samples > 0) {
    json u = json::object();
    for (const UncertainParameter& r : spec.uncertainty.ranges) u[r.parameter] = {r.lower, r.upper};
    u["samples"] = spec.uncertainty.samples;
    document["uncertainty"] = std::move(u);
  }
}

void write_robust(const RobustOutcome& robust, json& result) {
  result["cost"] = robust.cost;
  result["aggregate"] = json{
      {"method", to_string(robust.aggregate)},
      {"alpha", robust.aggregate == Aggregate::cvar ? json(robust.alpha) : json(nullptr)},
      {"cost", robust.cost},
      {"count", robust.scenarios.size()},
  };
  json list = json::array();
  for (const ScenarioOutcome& o : robust.scenarios) {
    json plant = overrides_to_json(o.scenario.overrides);
    if (o.scenario.nominal_given) plant["nominal"] = nominal_to_json(o.scenario.nominal);
    list.push_back(json{
        {"index", o.scenario.index},
        {"source", to_string(o.scenario.source)},
        {"plant", plant},
        {"cost", o.evaluation.cost},
        {"status", to_string(o.result.status)},
        {"message", o.result.message},
        {"metrics", to_json(o.result.metrics)},
        {"feasible", o.feasible()},
        {"constraints", constraints_to_json(o.constraints)},
    });
  }
  result["scenarios"] = std::move(list);
}

}  // namespace ehatune::wire::detail
