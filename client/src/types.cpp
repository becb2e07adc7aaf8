#include "ehatune/client/types.hpp"

#include "ehatune/wire/enum_names.hpp"

#include <array>
#include <cmath>
#include <limits>

namespace ehatune::client {

using nlohmann::json;

namespace {

const json& member(const json& j, const char* key, const std::string& path) {
  if (!j.is_object()) throw ProtocolError(path, "expected an object");
  const auto it = j.find(key);
  if (it == j.end()) throw ProtocolError(path + "/" + key, "missing");
  return *it;
}

double number(const json& j, const char* key, const std::string& path) {
  const json& v = member(j, key, path);
  if (!v.is_number()) throw ProtocolError(path + "/" + key, "expected a number");
  return v.get<double>();
}

std::optional<double> optional_number(const json& j, const char* key, const std::string& path) {
  if (!j.is_object() || !j.contains(key) || j.at(key).is_null()) return std::nullopt;
  return number(j, key, path);
}

std::size_t count(const json& j, const char* key, const std::string& path) {
  const json& v = member(j, key, path);
  if (!v.is_number_unsigned() && !(v.is_number_integer() && v.get<long long>() >= 0)) {
    throw ProtocolError(path + "/" + key, "expected a non-negative integer");
  }
  return v.get<std::size_t>();
}

std::string text(const json& j, const char* key, const std::string& path) {
  const json& v = member(j, key, path);
  if (!v.is_string()) throw ProtocolError(path + "/" + key, "expected a string");
  return v.get<std::string>();
}

std::optional<std::string> optional_text(const json& j, const char* key, const std::string& path) {
  if (!j.is_object() || !j.contains(key) || j.at(key).is_null()) return std::nullopt;
  return text(j, key, path);
}

bool boolean(const json& j, const char* key, const std::string& path) {
  const json& v = member(j, key, path);
  if (!v.is_boolean()) throw ProtocolError(path + "/" + key, "expected a boolean");
  return v.get<bool>();
}

json optional_member(const json& j, const char* key) {
  if (!j.is_object() || !j.contains(key)) return nullptr;
  return j.at(key);
}

template <class Enum, std::size_t N>
Enum enum_from_text(const std::array<Enum, N>& values, const std::string& value,
                    const std::string& path) {
  for (Enum e : values) {
    if (to_string(e) == value) return e;
  }
  throw ProtocolError(path, "unknown value \"" + value + "\"");
}

SimStatus sim_status(const std::string& value, const std::string& path) {
  return enum_from_text(
      std::array{SimStatus::ok, SimStatus::diverged, SimStatus::stroke_limit, SimStatus::cancelled},
      value, path);
}

std::vector<TracePoint> trace_from_json(const json& j, const std::string& path) {
  std::vector<TracePoint> out;
  if (j.is_null()) return out;
  const std::array<const char*, 5> columns{"t", "x_r", "x_p", "u", "e"};
  const std::size_t n = member(j, "t", path).size();
  for (const char* c : columns) {
    const json& col = member(j, c, path);
    if (!col.is_array()) throw ProtocolError(path + "/" + c, "expected an array");
    if (col.size() != n) throw ProtocolError(path + "/" + c, "columns of different lengths");
  }
  out.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    out[i] =
        TracePoint{j["t"][i].get<double>(), j["x_r"][i].get<double>(), j["x_p"][i].get<double>(),
                   j["u"][i].get<double>(), j["e"][i].get<double>()};
  }
  return out;
}

std::vector<IterationProgress> history_entries(const json& j, const std::string& path) {
  if (!j.is_array()) throw ProtocolError(path, "expected an array");
  std::vector<IterationProgress> out;
  out.reserve(j.size());
  for (std::size_t i = 0; i < j.size(); ++i) {
    try {
      out.push_back(iteration_from_json(j[i]));
    } catch (const ProtocolError& e) {
      throw ProtocolError(path + "/" + std::to_string(i) + e.path(), e.what());
    }
  }
  return out;
}

/// Rethrows a nlohmann type error as a protocol error.
template <class F>
auto guarded(F&& f) -> decltype(f()) {
  try {
    return f();
  } catch (const json::exception& e) {
    throw ProtocolError("", std::string("unexpected JSON: ") + e.what());
  }
}

}  // namespace

static_assert(static_cast<std::size_t>(JobState::cancelled) + 1 == wire::kJobStatusNames.size());

std::string_view to_string(JobState state) {
  return wire::enum_name(wire::kJobStatusNames, state);
}

std::optional<JobState> job_state_from_string(std::string_view text) {
  return wire::enum_value<JobState>(wire::kJobStatusNames, text);
}

bool is_finished(JobState state) {
  return state == JobState::succeeded || state == JobState::failed || state == JobState::cancelled;
}

JobInfo job_info_from_json(const json& j) {
  return guarded([&] {
    JobInfo out;
    out.id = text(j, "id", "");
    out.name = j.contains("name") && j.at("name").is_string() ? j.at("name").get<std::string>()
                                                              : std::string();
    const std::string status = text(j, "status", "");
    const auto state = job_state_from_string(status);
    if (!state) throw ProtocolError("/status", "unknown job status \"" + status + "\"");
    out.status = *state;
    const json& p = member(j, "progress", "");
    out.progress.iteration = count(p, "iteration", "/progress");
    out.progress.iterations = count(p, "iterations", "/progress");
    out.progress.evaluations = count(p, "evaluations", "/progress");
    out.progress.fraction = number(p, "fraction", "/progress");
    out.progress.elapsed_seconds = optional_number(p, "elapsed_seconds", "/progress");
    out.progress.eta_seconds = optional_number(p, "eta_seconds", "/progress");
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
    out.cancel_requested = j.contains("cancel_requested") && boolean(j, "cancel_requested", "");
    const json error = optional_member(j, "error");
    if (error.is_object()) {
      out.error_code = optional_text(error, "code", "/error");
      out.error_message = optional_text(error, "message", "/error");
    }
    out.has_result = j.contains("has_result") && boolean(j, "has_result", "");
    out.spec = optional_member(j, "spec");
    out.raw = j;
    return out;
  });
}

JobPage job_page_from_json(const json& j) {
  return guarded([&] {
    JobPage out;
    const json& jobs = member(j, "jobs", "");
    if (!jobs.is_array()) throw ProtocolError("/jobs", "expected an array");
    for (std::size_t i = 0; i < jobs.size(); ++i) {
      try {
        out.jobs.push_back(job_info_from_json(jobs[i]));
      } catch (const ProtocolError& e) {
        throw ProtocolError("/jobs/" + std::to_string(i) + e.path(), e.what());
      }
    }
    out.next = optional_text(j, "next", "");
    out.raw = j;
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
    out.best_cost = optional_number(j, "best_cost", "").value_or(out.gbest_cost);
    out.mean_cost = optional_number(j, "mean_cost", "");
    out.failed = j.contains("failed") ? count(j, "failed", "") : 0;
    out.diversity = optional_number(j, "diversity", "").value_or(0.0);
    out.raw = j;
    return out;
  });
}

History history_from_json(const json& j) {
  return guarded([&] {
    History out;
    out.id = text(j, "id", "");
    const std::string status = text(j, "status", "");
    const auto state = job_state_from_string(status);
    if (!state) throw ProtocolError("/status", "unknown job status \"" + status + "\"");
    out.status = *state;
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
    out.controller = enum_from_text(std::array{ControllerType::pid, ControllerType::smc_pid},
                                    text(j, "controller", ""), "/controller");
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
    m.overshoot_pct = optional_number(j, "overshoot", "");
    m.rise_time = optional_number(j, "rise_time", "");
    m.settling_time = optional_number(j, "settling_time", "");
    m.steady_state_error = optional_number(j, "steady_state_error", "");
    return m;
  });
}

SimStatus sim_status_from_json(const json& j) {
  if (!j.is_string()) throw ProtocolError("", "expected a simulation status string");
  return sim_status(j.get<std::string>(), "");
}

namespace {
/// Prefixes the path of a nested parse error.
template <class F>
auto nested(const std::string& path, F&& f) -> decltype(f()) {
  try {
    return f();
  } catch (const ProtocolError& e) {
    throw ProtocolError(path + e.path(), e.what());
  }
}
}  // namespace

SimulationResult simulation_from_json(const json& j) {
  return guarded([&] {
    SimulationResult out;
    out.status = sim_status(text(j, "status", ""), "/status");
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

ZieglerNicholsResult ziegler_nichols_from_json(const json& j) {
  return guarded([&] {
    ZieglerNicholsResult out;
    out.found = boolean(j, "found", "");
    out.simulations = count(j, "simulations", "");
    out.plant_steps = count(j, "plant_steps", "");
    if (!out.found) {
      out.message = optional_text(j, "message", "").value_or("");
      return out;
    }
    out.ku = number(j, "ku", "");
    out.tu = number(j, "tu", "");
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

TuningResult tuning_result_from_json(const json& j) {
  return guarded([&] {
    TuningResult out;
    out.method = text(j, "method", "");
    out.stop_reason = text(j, "stop_reason", "");
    out.gains = nested("/gains", [&] { return gains_from_json(member(j, "gains", "")); });
    out.cost = number(j, "cost", "");
    out.status = sim_status(text(j, "status", ""), "/status");
    out.message = optional_text(j, "message", "").value_or("");
    out.metrics = nested("/metrics", [&] { return metrics_from_json(member(j, "metrics", "")); });
    out.trace = trace_from_json(optional_member(j, "trace"), "/trace");
    out.history = history_entries(member(j, "history", ""), "/history");
    out.evaluations = count(j, "evaluations", "");
    out.elapsed_seconds = number(j, "elapsed_seconds", "");
    const json zn = optional_member(j, "ziegler_nichols");
    if (zn.is_object()) {
      out.ziegler_nichols =
          nested("/ziegler_nichols", [&] { return ziegler_nichols_from_json(zn); });
    }
    out.raw = j;
    return out;
  });
}

}  // namespace ehatune::client
