#include "ehatune/wire/swarm_state_json.hpp"

#include <cmath>
#include <limits>

#include "ehatune/wire/core_documents.hpp"
#include "ehatune/wire/polish_json.hpp"
#include "json_reader.hpp"

namespace ehatune::wire {

using detail::fail;
using detail::ObjectReader;
using nlohmann::json;

namespace {
// +infinity (a personal best before the first evaluation) has no JSON form: null.
json cost_to_json(double v) {
  return std::isfinite(v) ? json(v) : json(nullptr);
}

double cost_from_json(const json& j, const std::string& path) {
  if (j.is_null()) return std::numeric_limits<double>::infinity();
  return detail::as_number(j, path);
}

std::vector<double> numbers(ObjectReader& r, const std::string& key, bool costs = false) {
  const json* j = r.get(key);
  const std::string at = r.child(key);
  if (!j) fail("missing_key", at, "required");
  if (!j->is_array()) fail("wrong_type", at, "expected an array");
  std::vector<double> out;
  out.reserve(j->size());
  for (std::size_t i = 0; i < j->size(); ++i) {
    const std::string item = at + "/" + std::to_string(i);
    out.push_back(costs ? cost_from_json((*j)[i], item) : detail::as_number((*j)[i], item));
  }
  return out;
}

SimStatus status_from(const std::string& text, const std::string& path) {
  if (const auto s = sim_status_named(text)) return *s;
  fail("invalid_value", path, "unknown status \"" + text + "\"");
}
}  // namespace

json to_json(const SwarmState& s) {
  json pbest_costs = json::array();
  for (double c : s.pbest_costs) pbest_costs.push_back(cost_to_json(c));
  json pbest_status = json::array();
  for (SimStatus st : s.pbest_status) pbest_status.push_back(name(st));
  json rng = json::array();
  for (const Rng::State& st : s.rng) rng.push_back(json(st));
  json out{
      {"iteration", s.iteration},
      {"evaluations", s.evaluations},
      {"dimension", s.dimension},
      {"positions", s.positions},
      {"velocities", s.velocities},
      {"pbest_positions", s.pbest_positions},
      {"pbest_costs", pbest_costs},
      {"pbest_status", pbest_status},
      {"pbest_violations", s.pbest_violations},
      {"gbest_position", s.gbest_position},
      {"gbest_cost", cost_to_json(s.gbest_cost)},
      {"gbest_status", name(s.gbest_status)},
      {"gbest_violation", s.gbest_violation},
      {"rng", rng},
      {"last_improvement", s.last_improvement},
      {"stall_reference_cost", cost_to_json(s.stall_reference_cost)},
      {"stall_reference_violation", s.stall_reference_violation},
  };
  if (s.polish) out["polish"] = to_json(*s.polish);  // a polish under way (absent otherwise)
  return out;
}

SwarmState swarm_state_from_json(const json& document) {
  ObjectReader r(document, "");
  constexpr auto kMax = std::numeric_limits<std::uint64_t>::max();
  SwarmState s;
  for (const char* key : {"iteration", "evaluations", "dimension", "pbest_status", "rng"}) {
    if (!r.has(key)) fail("missing_key", r.child(key), "required");
  }
  s.iteration = r.integer("iteration", 0, 0, kMax);
  s.evaluations = r.integer("evaluations", 0, 0, kMax);
  s.dimension = r.integer("dimension", 0, 0, kMax);
  s.positions = numbers(r, "positions");
  s.velocities = numbers(r, "velocities");
  s.pbest_positions = numbers(r, "pbest_positions");
  s.pbest_costs = numbers(r, "pbest_costs", true);
  if (const json* st = r.get("pbest_status"); st && st->is_array()) {
    for (std::size_t i = 0; i < st->size(); ++i) {
      const std::string at = r.child("pbest_status") + "/" + std::to_string(i);
      if (!(*st)[i].is_string()) fail("wrong_type", at, "expected a status name");
      s.pbest_status.push_back(status_from((*st)[i].get<std::string>(), at));
    }
  } else {
    fail("wrong_type", r.child("pbest_status"), "expected an array of status names");
  }
  // Checkpoints written before constraints existed have no violations: all 0.
  if (r.has("pbest_violations")) {
    s.pbest_violations = numbers(r, "pbest_violations");
    for (std::size_t i = 0; i < s.pbest_violations.size(); ++i) {
      if (!(s.pbest_violations[i] >= 0.0)) {
        fail("out_of_range", r.child("pbest_violations") + "/" + std::to_string(i),
             "expected a violation >= 0");
      }
    }
  } else {
    s.pbest_violations.assign(s.pbest_costs.size(), 0.0);
  }
  s.gbest_position = numbers(r, "gbest_position");
  const json* gc = r.get("gbest_cost");
  s.gbest_cost =
      gc ? cost_from_json(*gc, r.child("gbest_cost")) : std::numeric_limits<double>::infinity();
  s.gbest_status = status_from(r.string("gbest_status", "ok"), r.child("gbest_status"));
  s.gbest_violation = r.number("gbest_violation", 0.0);
  if (!(s.gbest_violation >= 0.0))
    fail("out_of_range", r.child("gbest_violation"), "expected a violation >= 0");
  const json* rng = r.get("rng");
  if (!rng || !rng->is_array())
    fail("wrong_type", r.child("rng"), "expected an array of RNG states");
  for (std::size_t i = 0; i < rng->size(); ++i) {
    const json& w = (*rng)[i];
    const std::string at = r.child("rng") + "/" + std::to_string(i);
    if (!w.is_array() || w.size() != 4) fail("wrong_type", at, "expected 4 unsigned 64-bit words");
    Rng::State st{};
    for (std::size_t k = 0; k < 4; ++k) {
      if (!w[k].is_number_unsigned() &&
          !(w[k].is_number_integer() && w[k].get<std::int64_t>() >= 0)) {
        fail("wrong_type", at + "/" + std::to_string(k), "expected an unsigned 64-bit word");
      }
      st[k] = w[k].get<std::uint64_t>();
    }
    s.rng.push_back(st);
  }
  s.last_improvement = r.integer("last_improvement", 0, 0, kMax);
  const json* src = r.get("stall_reference_cost");
  s.stall_reference_cost = src ? cost_from_json(*src, r.child("stall_reference_cost")) : 0.0;
  s.stall_reference_violation = r.number("stall_reference_violation", 0.0);
  if (!(s.stall_reference_violation >= 0.0)) {
    fail("out_of_range", r.child("stall_reference_violation"), "expected a violation >= 0");
  }
  // Checkpoints taken before (or without) a polish have no "polish" object.
  if (const json* p = r.get("polish")) s.polish = polish_state_from_json(*p, r.child("polish"));
  r.finish();
  return s;
}

}  // namespace ehatune::wire
