#include "ehatune/wire/polish_json.hpp"

#include <limits>

#include "json_reader.hpp"

namespace ehatune::wire {

using detail::fail;
using detail::ObjectReader;
using nlohmann::json;

namespace {
std::vector<double> number_array(ObjectReader& r, const std::string& key) {
  const json* j = r.get(key);
  const std::string at = r.child(key);
  if (!j) fail("missing_key", at, "required");
  if (!j->is_array()) fail("wrong_type", at, "expected an array of numbers");
  std::vector<double> out;
  out.reserve(j->size());
  for (std::size_t i = 0; i < j->size(); ++i)
    out.push_back(detail::as_number((*j)[i], at + "/" + std::to_string(i)));
  return out;
}
}  // namespace

NelderMeadSettings read_polish(const json& j, const std::string& at, std::size_t max_evaluations) {
  ObjectReader r(j, at);
  NelderMeadSettings s;
  const std::string method = r.string("method", "nelder_mead");
  if (method != "nelder_mead") {
    fail("invalid_value", r.child("method"),
         "unknown polish method \"" + method + "\" (known: nelder_mead)");
  }
  s.evaluations = r.integer("evaluations", s.evaluations, 1, max_evaluations);
  r.finish();
  return s;
}

json to_json(const NelderMeadSettings& s) {
  return json{{"method", "nelder_mead"}, {"evaluations", s.evaluations}};
}

json to_json(const PolishSummary& s) {
  return json{{"method", "nelder_mead"},      {"budget", s.budget},
              {"evaluations", s.evaluations}, {"cost_before", s.cost_before},
              {"cost_after", s.cost_after},   {"stop", to_string(s.stop)}};
}

json to_json(const PolishState& s) {
  json status = json::array();
  for (SimStatus st : s.status) status.push_back(to_string(st));
  return json{{"pso_iteration", s.pso_iteration},
              {"pso_evaluations", s.pso_evaluations},
              {"steps", s.steps},
              {"evaluations", s.evaluations},
              {"dimension", s.dimension},
              {"vertices", s.vertices},
              {"costs", s.costs},
              {"status", status},
              {"violations", s.violations}};
}

PolishState polish_state_from_json(const json& j, const std::string& at) {
  ObjectReader r(j, at);
  constexpr auto kMax = std::numeric_limits<std::uint64_t>::max();
  for (const char* key :
       {"pso_iteration", "pso_evaluations", "steps", "evaluations", "dimension", "status"}) {
    if (!r.has(key)) fail("missing_key", r.child(key), "required");
  }
  PolishState s;
  s.pso_iteration = r.integer("pso_iteration", 0, 0, kMax);
  s.pso_evaluations = r.integer("pso_evaluations", 0, 0, kMax);
  s.steps = r.integer("steps", 0, 1, kMax);
  s.evaluations = r.integer("evaluations", 0, 0, kMax);
  s.dimension = r.integer("dimension", 0, 1, kMax);
  s.vertices = number_array(r, "vertices");
  s.costs = number_array(r, "costs");
  s.violations = number_array(r, "violations");
  const json* st = r.get("status");
  if (!st->is_array()) fail("wrong_type", r.child("status"), "expected an array of status names");
  for (std::size_t i = 0; i < st->size(); ++i) {
    const std::string item = r.child("status") + "/" + std::to_string(i);
    if (!(*st)[i].is_string()) fail("wrong_type", item, "expected a status name");
    const std::string name = (*st)[i].get<std::string>();
    bool found = false;
    for (SimStatus v :
         {SimStatus::ok, SimStatus::diverged, SimStatus::stroke_limit, SimStatus::cancelled}) {
      if (to_string(v) == name) {
        s.status.push_back(v);
        found = true;
      }
    }
    if (!found) fail("invalid_value", item, "unknown status \"" + name + "\"");
  }
  const std::size_t n = s.dimension + 1;
  if (s.vertices.size() != n * s.dimension) {
    fail("invalid_value", r.child("vertices"),
         "expected " + std::to_string(n * s.dimension) + " numbers ((dimension + 1) x dimension)");
  }
  for (const char* key : {"costs", "status", "violations"}) {
    const std::size_t size = std::string(key) == "costs"    ? s.costs.size()
                             : std::string(key) == "status" ? s.status.size()
                                                            : s.violations.size();
    if (size != n) {
      fail("invalid_value", r.child(key),
           "expected " + std::to_string(n) + " entries (one per vertex)");
    }
  }
  for (std::size_t i = 0; i < n; ++i) {
    if (!(s.violations[i] >= 0.0)) {
      fail("out_of_range", r.child("violations") + "/" + std::to_string(i),
           "expected a violation >= 0");
    }
  }
  r.finish();
  return s;
}

}  // namespace ehatune::wire
