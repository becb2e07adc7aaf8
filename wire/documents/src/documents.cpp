// Readers of every document into the plain values of documents.hpp, and the writers of the job,
// progress and error documents. Names of enum values come from enum_names.hpp only.

#include "ehatune/wire/documents.hpp"

#include <array>
#include <cmath>
#include <limits>

#include "ehatune/wire/enum_names.hpp"

namespace ehatune::wire::doc {

using nlohmann::json;

// Every enum here mirrors its table, enumerator for enumerator.
static_assert(static_cast<std::size_t>(JobState::cancelled) + 1 == kJobStatusNames.size());
static_assert(static_cast<std::size_t>(SimStatus::cancelled) + 1 == kSimStatusNames.size());
static_assert(static_cast<std::size_t>(ControllerType::smc_pid) + 1 == kControllerTypeNames.size());
static_assert(static_cast<std::size_t>(Phase::polish) + 1 == kPhaseNames.size());
static_assert(static_cast<std::size_t>(PolishStep::shrink) + 1 == kPolishStepNames.size());
static_assert(static_cast<std::size_t>(PolishStop::cancelled) + 1 == kPolishStopNames.size());
static_assert(static_cast<std::size_t>(AggregateMethod::cvar) + 1 == kAggregateNames.size());
static_assert(static_cast<std::size_t>(ScenarioSource::uncertainty) + 1 ==
              kScenarioSourceNames.size());
static_assert(static_cast<std::size_t>(IdentificationMode::closed_loop) + 1 ==
              kIdentificationModeNames.size());
static_assert(static_cast<std::size_t>(Bound::min) + 1 == kBoundNames.size());

std::string_view to_string(JobState v) {
  return enum_name(kJobStatusNames, v);
}
std::string_view to_string(SimStatus v) {
  return enum_name(kSimStatusNames, v);
}
std::string_view to_string(ControllerType v) {
  return enum_name(kControllerTypeNames, v);
}
std::string_view to_string(Phase v) {
  return enum_name(kPhaseNames, v);
}
std::string_view to_string(PolishStep v) {
  return enum_name(kPolishStepNames, v);
}
std::string_view to_string(PolishStop v) {
  return enum_name(kPolishStopNames, v);
}
std::string_view to_string(AggregateMethod v) {
  return enum_name(kAggregateNames, v);
}
std::string_view to_string(ScenarioSource v) {
  return enum_name(kScenarioSourceNames, v);
}
std::string_view to_string(IdentificationMode v) {
  return enum_name(kIdentificationModeNames, v);
}
std::string_view to_string(Bound v) {
  return enum_name(kBoundNames, v);
}

std::optional<JobState> job_state_from_string(std::string_view text) {
  return enum_value<JobState>(kJobStatusNames, text);
}

bool is_finished(JobState state) {
  return state == JobState::succeeded || state == JobState::failed || state == JobState::cancelled;
}

namespace {

const json& member(const json& j, const char* key, const std::string& path) {
  if (!j.is_object()) throw DocumentError(path, "expected an object");
  const auto it = j.find(key);
  if (it == j.end()) throw DocumentError(path + "/" + key, "missing");
  return *it;
}

bool present(const json& j, const char* key) {
  return j.is_object() && j.contains(key) && !j.at(key).is_null();
}

double number(const json& j, const char* key, const std::string& path) {
  const json& v = member(j, key, path);
  if (!v.is_number()) throw DocumentError(path + "/" + key, "expected a number");
  return v.get<double>();
}

std::optional<double> optional_number(const json& j, const char* key, const std::string& path) {
  if (!present(j, key)) return std::nullopt;
  return number(j, key, path);
}

std::size_t count(const json& j, const char* key, const std::string& path) {
  const json& v = member(j, key, path);
  if (!v.is_number_unsigned() && !(v.is_number_integer() && v.get<long long>() >= 0)) {
    throw DocumentError(path + "/" + key, "expected a non-negative integer");
  }
  return v.get<std::size_t>();
}

std::string text(const json& j, const char* key, const std::string& path) {
  const json& v = member(j, key, path);
  if (!v.is_string()) throw DocumentError(path + "/" + key, "expected a string");
  return v.get<std::string>();
}

std::optional<std::string> optional_text(const json& j, const char* key, const std::string& path) {
  if (!present(j, key)) return std::nullopt;
  return text(j, key, path);
}

bool boolean(const json& j, const char* key, const std::string& path) {
  const json& v = member(j, key, path);
  if (!v.is_boolean()) throw DocumentError(path + "/" + key, "expected a boolean");
  return v.get<bool>();
}

std::optional<bool> optional_boolean(const json& j, const char* key, const std::string& path) {
  if (!present(j, key)) return std::nullopt;
  return boolean(j, key, path);
}

json optional_member(const json& j, const char* key) {
  if (!j.is_object() || !j.contains(key)) return nullptr;
  return j.at(key);
}

/// The enumerator `j[key]` names in `names`.
template <class Enum, std::size_t N>
Enum named(const std::array<std::string_view, N>& names, const json& j, const char* key,
           const std::string& path) {
  const std::string value = text(j, key, path);
  if (const auto e = enum_value<Enum>(names, value)) return *e;
  throw DocumentError(path + "/" + key, "unknown value \"" + value + "\"");
}

template <class Enum, std::size_t N>
std::optional<Enum> optional_named(const std::array<std::string_view, N>& names, const json& j,
                                   const char* key, const std::string& path) {
  if (!present(j, key)) return std::nullopt;
  return named<Enum>(names, j, key, path);
}

/// An array of numbers (null reads as NaN).
std::vector<double> numbers(const json& j, const char* key, const std::string& path) {
  const json& v = member(j, key, path);
  if (!v.is_array()) throw DocumentError(path + "/" + key, "expected an array");
  std::vector<double> out;
  out.reserve(v.size());
  for (std::size_t i = 0; i < v.size(); ++i) {
    if (v[i].is_null()) {  // a non-finite sample (a diverged run): JSON has no NaN
      out.push_back(std::numeric_limits<double>::quiet_NaN());
      continue;
    }
    if (!v[i].is_number()) {
      throw DocumentError(path + "/" + key + "/" + std::to_string(i), "expected a number");
    }
    out.push_back(v[i].get<double>());
  }
  return out;
}

std::vector<TracePoint> trace_from_json(const json& j, const std::string& path) {
  std::vector<TracePoint> out;
  if (j.is_null()) return out;
  const std::array<std::vector<double>, 5> c{numbers(j, "t", path), numbers(j, "x_r", path),
                                             numbers(j, "x_p", path), numbers(j, "u", path),
                                             numbers(j, "e", path)};
  const std::array<const char*, 5> names{"t", "x_r", "x_p", "u", "e"};
  for (std::size_t k = 1; k < c.size(); ++k) {
    if (c[k].size() != c[0].size()) {
      throw DocumentError(path + "/" + names[k], "length " + std::to_string(c[k].size()) +
                                                     ", expected " + std::to_string(c[0].size()) +
                                                     " (as /t)");
    }
  }
  out.resize(c[0].size());
  for (std::size_t i = 0; i < out.size(); ++i) {
    out[i] = TracePoint{c[0][i], c[1][i], c[2][i], c[3][i], c[4][i]};
  }
  return out;
}

/// Prefixes the path of a nested read error.
template <class F>
auto nested(const std::string& path, F&& f) -> decltype(f()) {
  try {
    return f();
  } catch (const DocumentError& e) {
    throw DocumentError(path + e.path(), e.what());
  }
}

/// Rethrows a nlohmann type error as a document error.
template <class F>
auto guarded(F&& f) -> decltype(f()) {
  try {
    return f();
  } catch (const json::exception& e) {
    throw DocumentError("", std::string("unexpected JSON: ") + e.what());
  }
}

std::vector<IterationProgress> history_entries(const json& j, const std::string& path) {
  if (!j.is_array()) throw DocumentError(path, "expected an array");
  std::vector<IterationProgress> out;
  out.reserve(j.size());
  for (std::size_t i = 0; i < j.size(); ++i) {
    out.push_back(
        nested(path + "/" + std::to_string(i), [&] { return iteration_from_json(j[i]); }));
  }
  return out;
}

/// Reads the `status` text of a document's run (kSimStatusNames).
SimStatus run_status(const json& j, const char* key, const std::string& path) {
  return named<SimStatus>(kSimStatusNames, j, key, path);
}

}  // namespace

JobProgressInfo progress_from_json(const json& p) {
  return guarded([&] {
    JobProgressInfo out;
    out.iteration = count(p, "iteration", "");
    out.iterations = count(p, "iterations", "");
    out.evaluations = count(p, "evaluations", "");
    out.fraction = number(p, "fraction", "");
    out.elapsed_seconds = optional_number(p, "elapsed_seconds", "");
    out.eta_seconds = optional_number(p, "eta_seconds", "");
    out.phase = optional_named<Phase>(kPhaseNames, p, "phase", "");
    return out;
  });
}

JobInfo job_info_from_json(const json& j) {
  return guarded([&] {
    JobInfo out;
    out.id = text(j, "id", "");
    out.name = j.contains("name") && j.at("name").is_string() ? j.at("name").get<std::string>()
                                                              : std::string();
    out.status = named<JobState>(kJobStatusNames, j, "status", "");
    out.progress =
        nested("/progress", [&] { return progress_from_json(member(j, "progress", "")); });
    const json best = optional_member(j, "best");
    if (best.is_object()) {
      out.best_cost = number(best, "cost", "/best");
      out.best_status = optional_text(best, "status", "/best");
      out.best_gains = optional_member(best, "gains");
    }
    out.created_at = optional_text(j, "created_at", "").value_or("");
    out.started_at = optional_text(j, "started_at", "");
    out.finished_at = optional_text(j, "finished_at", "");
    out.stop_reason = optional_text(j, "stop_reason", "");
    out.cancel_requested = optional_boolean(j, "cancel_requested", "").value_or(false);
    const json error = optional_member(j, "error");
    if (error.is_object()) {
      out.error_code = optional_text(error, "code", "/error");
      out.error_message = optional_text(error, "message", "/error");
    }
    out.has_result = optional_boolean(j, "has_result", "").value_or(false);
    out.spec = optional_member(j, "spec");
    out.raw = j;
    return out;
  });
}

JobPage job_page_from_json(const json& j) {
  return guarded([&] {
    JobPage out;
    const json& jobs = member(j, "jobs", "");
    if (!jobs.is_array()) throw DocumentError("/jobs", "expected an array");
    for (std::size_t i = 0; i < jobs.size(); ++i) {
      out.jobs.push_back(
          nested("/jobs/" + std::to_string(i), [&] { return job_info_from_json(jobs[i]); }));
    }
    out.next = optional_text(j, "next", "");
    out.raw = j;
    return out;
  });
}

ErrorInfo error_from_json(const json& j) {
  return guarded([&] {
    const json& e = member(j, "error", "");
    ErrorInfo out;
    out.code = text(e, "code", "/error");
    out.message = optional_text(e, "message", "/error").value_or("");
    out.path = optional_text(e, "path", "/error").value_or("");
    return out;
  });
}

IterationProgress iteration_from_json(const json& j) {
  return guarded([&] {
    IterationProgress out;
    out.iteration = count(j, "iteration", "");
    out.evaluations = count(j, "evaluations", "");
    out.gbest = optional_member(j, "gbest");
    out.gbest_cost = number(j, "gbest_cost", "");
    out.gbest_status = optional_text(j, "gbest_status", "").value_or("ok");
    out.gbest_feasible = optional_boolean(j, "gbest_feasible", "");
    out.gbest_violation = optional_number(j, "gbest_violation", "");
    out.best_cost = optional_number(j, "best_cost", "").value_or(out.gbest_cost);
    out.mean_cost = optional_number(j, "mean_cost", "");
    out.failed = present(j, "failed") ? count(j, "failed", "") : 0;
    out.diversity = optional_number(j, "diversity", "").value_or(0.0);
    out.phase = optional_named<Phase>(kPhaseNames, j, "phase", "");
    out.step = optional_named<PolishStep>(kPolishStepNames, j, "step", "");
    out.raw = j;
    return out;
  });
}

History history_from_json(const json& j) {
  return guarded([&] {
    History out;
    out.id = text(j, "id", "");
    out.status = named<JobState>(kJobStatusNames, j, "status", "");
    out.since = count(j, "since", "");
    out.next_since = count(j, "next_since", "");
    out.iterations = count(j, "iterations", "");
    out.entries = history_entries(member(j, "history", ""), "/history");
    out.raw = j;
    return out;
  });
}

ControllerGains gains_from_json(const json& j) {
  return guarded([&] {
    ControllerGains out;
    out.controller = named<ControllerType>(kControllerTypeNames, j, "controller", "");
    out.parallel = PidGains{number(j, "kp", ""), number(j, "ki", ""), number(j, "kd", "")};
    out.smc = SmcParams{number(j, "lambda", ""), number(j, "k_s", ""), number(j, "phi", "")};
    const json standard = optional_member(j, "standard");
    if (standard.is_object()) {
      const std::optional<double> ti = optional_number(standard, "ti", "/standard");
      out.standard = StandardGains{number(standard, "kp", "/standard"),
                                   ti.value_or(std::numeric_limits<double>::infinity()),
                                   number(standard, "td", "/standard")};
    }
    return out;
  });
}

Metrics metrics_from_json(const json& j) {
  return guarded([&] {
    Metrics m;
    m.rmse = number(j, "rmse", "");
    m.iae = number(j, "iae", "");
    m.ise = number(j, "ise", "");
    m.itae = number(j, "itae", "");
    m.max_abs_error = number(j, "max_abs_error", "");
    m.control_effort = number(j, "control_effort", "");
    m.chattering = number(j, "chattering", "");
    m.saturation_fraction = number(j, "saturation_fraction", "");
    m.samples = count(j, "samples", "");
    m.overshoot = optional_number(j, "overshoot", "");
    m.rise_time = optional_number(j, "rise_time", "");
    m.settling_time = optional_number(j, "settling_time", "");
    m.steady_state_error = optional_number(j, "steady_state_error", "");
    return m;
  });
}

SimStatus sim_status_from_json(const json& j) {
  if (!j.is_string()) throw DocumentError("", "expected a simulation status string");
  const std::string value = j.get<std::string>();
  if (const auto s = enum_value<SimStatus>(kSimStatusNames, value)) return *s;
  throw DocumentError("", "unknown value \"" + value + "\"");
}

std::vector<ConstraintResult> constraints_from_json(const json& j) {
  return guarded([&] {
    std::vector<ConstraintResult> out;
    if (j.is_null()) return out;
    if (!j.is_object()) throw DocumentError("", "expected an object");
    for (const auto& [metric, bounds] : j.items()) {
      const std::string path = "/" + metric;
      if (!bounds.is_object()) throw DocumentError(path, "expected an object");
      for (const auto& [bound, c] : bounds.items()) {
        const std::string at = path + "/" + bound;
        const auto b = enum_value<Bound>(kBoundNames, bound);
        if (!b) throw DocumentError(at, "unknown bound (expected max or min)");
        out.push_back(ConstraintResult{metric, *b, number(c, "value", at), number(c, "limit", at),
                                       number(c, "margin", at), number(c, "violation", at)});
      }
    }
    return out;
  });
}

SimulationResult simulation_from_json(const json& j) {
  return guarded([&] {
    SimulationResult out;
    out.status = run_status(j, "status", "");
    out.message = optional_text(j, "message", "").value_or("");
    out.time_reached = number(j, "time_reached", "");
    out.plant_steps = count(j, "plant_steps", "");
    out.gains = nested("/gains", [&] { return gains_from_json(member(j, "gains", "")); });
    out.cost = number(j, "cost", "");
    out.metrics = nested("/metrics", [&] { return metrics_from_json(member(j, "metrics", "")); });
    out.trace = trace_from_json(optional_member(j, "trace"), "/trace");
    out.raw = j;
    return out;
  });
}

ZieglerNichols ziegler_nichols_from_json(const json& j) {
  return guarded([&] {
    ZieglerNichols out;
    out.raw = j;
    out.found = boolean(j, "found", "");
    out.simulations = count(j, "simulations", "");
    out.plant_steps = count(j, "plant_steps", "");
    if (!out.found) {
      out.message = optional_text(j, "message", "").value_or("");
      return out;
    }
    out.ku = number(j, "ku", "");
    out.tu = number(j, "tu", "");
    out.envelope_slope = optional_number(j, "envelope_slope", "");
    out.watch_seconds = optional_number(j, "watch_seconds", "");
    out.envelope_slope_resolution = optional_number(j, "envelope_slope_resolution", "");
    const json& rows = member(j, "rows", "");
    const auto row = [&](const char* name) {
      const json& r = member(rows, name, "/rows");
      const std::string path = std::string("/rows/") + name;
      ZieglerNicholsRow z;
      z.parallel = PidGains{number(r, "kp", path), number(r, "ki", path), number(r, "kd", path)};
      z.standard = StandardGains{
          number(r, "kp", path),
          optional_number(r, "ti", path).value_or(std::numeric_limits<double>::infinity()),
          number(r, "td", path)};
      return z;
    };
    out.p = row("p");
    out.pi = row("pi");
    out.pid = row("pid");
    return out;
  });
}

namespace {

Recheck recheck_from_json(const json& r) {
  return Recheck{number(r, "step", ""),      number(r, "cost", ""),
                 number(r, "cost_fine", ""), number(r, "rel", ""),
                 number(r, "tolerance", ""), run_status(r, "status_fine", ""),
                 boolean(r, "exceeded", "")};
}

Aggregate aggregate_from_json(const json& a) {
  Aggregate out;
  out.method = named<AggregateMethod>(kAggregateNames, a, "method", "");
  out.alpha = optional_number(a, "alpha", "");
  out.cost = number(a, "cost", "");
  out.count = count(a, "count", "");
  return out;
}

ScenarioResult scenario_from_json(const json& s) {
  ScenarioResult out;
  out.index = count(s, "index", "");
  out.source = named<ScenarioSource>(kScenarioSourceNames, s, "source", "");
  out.plant = optional_member(s, "plant");
  if (!out.plant.is_null() && !out.plant.is_object()) {
    throw DocumentError("/plant", "expected an object");
  }
  out.cost = number(s, "cost", "");
  out.status = run_status(s, "status", "");
  out.message = optional_text(s, "message", "").value_or("");
  out.metrics = nested("/metrics", [&] { return metrics_from_json(member(s, "metrics", "")); });
  out.feasible = optional_boolean(s, "feasible", "");
  out.constraints = nested(
      "/constraints", [&] { return constraints_from_json(optional_member(s, "constraints")); });
  return out;
}

Polish polish_from_json(const json& p) {
  Polish out;
  out.method = text(p, "method", "");
  out.budget = count(p, "budget", "");
  out.evaluations = count(p, "evaluations", "");
  out.cost_before = number(p, "cost_before", "");
  out.cost_after = number(p, "cost_after", "");
  out.stop = named<PolishStop>(kPolishStopNames, p, "stop", "");
  return out;
}

Identification identification_from_json(const json& i) {
  Identification out;
  out.mode = named<IdentificationMode>(kIdentificationModeNames, i, "mode", "");
  out.samples = count(i, "samples", "");
  const json& parameters = member(i, "parameters", "");
  if (!parameters.is_object()) throw DocumentError("/parameters", "expected an object");
  for (const auto& [name, value] : parameters.items()) {
    if (!value.is_number()) throw DocumentError("/parameters/" + name, "expected a number");
    out.parameters.push_back(FittedParameter{name, value.get<double>()});
  }
  out.fit_rmse = number(i, "fit_rmse", "");
  const json residual = optional_member(i, "residual");
  if (!residual.is_null()) {
    out.t = numbers(residual, "t", "/residual");
    out.x_p_measured = numbers(residual, "x_p_measured", "/residual");
    out.x_p_simulated = numbers(residual, "x_p_simulated", "/residual");
    out.residual = numbers(residual, "residual", "/residual");
    const std::array<std::pair<const char*, std::size_t>, 3> lengths{
        std::pair{"x_p_measured", out.x_p_measured.size()},
        std::pair{"x_p_simulated", out.x_p_simulated.size()},
        std::pair{"residual", out.residual.size()}};
    for (const auto& [name, n] : lengths) {
      if (n != out.t.size()) {
        throw DocumentError(std::string("/residual/") + name,
                            "length " + std::to_string(n) + ", expected " +
                                std::to_string(out.t.size()) + " (as /residual/t)");
      }
    }
  }
  return out;
}

}  // namespace

TuningResult tuning_result_from_json(const json& j) {
  return guarded([&] {
    TuningResult out;
    out.method = text(j, "method", "");
    out.stop_reason = text(j, "stop_reason", "");
    out.gains = nested("/gains", [&] { return gains_from_json(member(j, "gains", "")); });
    out.cost = number(j, "cost", "");
    out.status = run_status(j, "status", "");
    out.message = optional_text(j, "message", "").value_or("");
    out.metrics = nested("/metrics", [&] { return metrics_from_json(member(j, "metrics", "")); });
    out.trace = trace_from_json(optional_member(j, "trace"), "/trace");
    out.history = history_entries(member(j, "history", ""), "/history");
    out.evaluations = count(j, "evaluations", "");
    out.elapsed_seconds = number(j, "elapsed_seconds", "");
    out.feasible = optional_boolean(j, "feasible", "");
    out.constraints = nested(
        "/constraints", [&] { return constraints_from_json(optional_member(j, "constraints")); });
    if (present(j, "recheck")) {
      out.recheck = nested("/recheck", [&] { return recheck_from_json(j.at("recheck")); });
    }
    if (present(j, "warnings")) {
      const json& w = j.at("warnings");
      if (!w.is_array()) throw DocumentError("/warnings", "expected an array");
      for (std::size_t i = 0; i < w.size(); ++i) {
        if (!w[i].is_string()) {
          throw DocumentError("/warnings/" + std::to_string(i), "expected a string");
        }
        out.warnings.push_back(w[i].get<std::string>());
      }
    }
    if (present(j, "aggregate")) {
      out.aggregate = nested("/aggregate", [&] { return aggregate_from_json(j.at("aggregate")); });
    }
    if (present(j, "scenarios")) {
      const json& s = j.at("scenarios");
      if (!s.is_array()) throw DocumentError("/scenarios", "expected an array");
      for (std::size_t i = 0; i < s.size(); ++i) {
        out.scenarios.push_back(
            nested("/scenarios/" + std::to_string(i), [&] { return scenario_from_json(s[i]); }));
      }
    }
    if (present(j, "polish")) {
      out.polish = nested("/polish", [&] { return polish_from_json(j.at("polish")); });
    }
    if (present(j, "identification")) {
      out.identification = nested("/identification",
                                  [&] { return identification_from_json(j.at("identification")); });
    }
    out.plant = optional_member(j, "plant");
    const json zn = optional_member(j, "ziegler_nichols");
    if (zn.is_object()) {
      out.ziegler_nichols =
          nested("/ziegler_nichols", [&] { return ziegler_nichols_from_json(zn); });
    }
    out.raw = j;
    return out;
  });
}

// --- writers ---------------------------------------------------------------------------------

namespace {
json optional_value(const std::optional<double>& v) {
  return v ? json(*v) : json(nullptr);
}
json optional_value(const std::optional<std::string>& v) {
  return v ? json(*v) : json(nullptr);
}
}  // namespace

json job_links(const std::string& id) {
  const std::string self = "/v1/jobs/" + id;
  return json{{"self", self},
              {"history", self + "/history"},
              {"result", self + "/result"},
              {"events", self + "/events"}};
}

json to_json(const JobProgressInfo& p) {
  json out{{"iteration", p.iteration},
           {"iterations", p.iterations},
           {"evaluations", p.evaluations},
           {"fraction", p.fraction},
           {"elapsed_seconds", optional_value(p.elapsed_seconds)},
           {"eta_seconds", optional_value(p.eta_seconds)}};
  if (p.phase) out["phase"] = to_string(*p.phase);
  return out;
}

json to_json(const JobInfo& job) {
  json out{
      {"id", job.id},
      {"name", job.name},
      {"status", to_string(job.status)},
      {"progress", to_json(job.progress)},
      {"best", nullptr},
      {"created_at", job.created_at},
      {"started_at", optional_value(job.started_at)},
      {"finished_at", optional_value(job.finished_at)},
      {"stop_reason", optional_value(job.stop_reason)},
      {"cancel_requested", job.cancel_requested},
      {"error", nullptr},
      {"has_result", job.has_result},
      {"links", job_links(job.id)},
  };
  if (job.best_cost) {
    out["best"] = json{{"cost", *job.best_cost},
                       {"status", job.best_status.value_or("ok")},
                       {"gains", job.best_gains}};
  }
  if (job.error_code) {
    out["error"] = json{{"code", *job.error_code}, {"message", job.error_message.value_or("")}};
  }
  if (!job.spec.is_null()) out["spec"] = job.spec;
  return out;
}

json to_json(const ErrorInfo& e) {
  return json{{"error", {{"code", e.code}, {"message", e.message}, {"path", e.path}}}};
}

}  // namespace ehatune::wire::doc
