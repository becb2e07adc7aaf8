#include "ehatune/core/identification.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <stdexcept>

#include "check.hpp"
#include "ehatune/core/batch_evaluator.hpp"
#include "ehatune/core/job.hpp"
#include "ehatune/core/lane_engine.hpp"
#include "ehatune/core/nelder_mead.hpp"
#include "ehatune/core/rk4.hpp"
#include "lane_kernel.hpp"

namespace ehatune {

using detail::describe;
using detail::get_state;
using detail::LaneBlock;
using detail::put_coefficients;
using detail::put_state;
using detail::require;

const std::vector<IdentifiableParameter>& identifiable_parameters() {
  static const std::vector<IdentifiableParameter> all{
      {"Ps", &RigParams::Ps},   {"Pr", &RigParams::Pr},     {"beta", &RigParams::beta},
      {"A", &RigParams::A},     {"x_s", &RigParams::x_s},   {"V_line", &RigParams::V_line},
      {"M", &RigParams::M},     {"B", &RigParams::B},       {"K_s", &RigParams::K_s},
      {"w_n", &RigParams::w_n}, {"zeta", &RigParams::zeta}, {"K_v", &RigParams::K_v},
      {"C_i", &RigParams::C_i}, {"C_e", &RigParams::C_e},   {"delta", &RigParams::delta},
      {"F_c", &RigParams::F_c}, {"F_s", &RigParams::F_s},   {"v_s", &RigParams::v_s},
      {"v_t", &RigParams::v_t},
  };
  return all;
}

std::optional<IdentifiableParameter> identifiable_parameter(std::string_view name) {
  for (const IdentifiableParameter& p : identifiable_parameters())
    if (p.name == name) return p;
  return std::nullopt;
}

bool spans_decades(double lower, double upper) {
  return lower > 0.0 && upper > 10.0 * lower;
}

std::string_view to_string(IdentificationMode mode) {
  switch (mode) {
    case IdentificationMode::open_loop:
      return "open_loop";
    case IdentificationMode::closed_loop:
      return "closed_loop";
  }
  return "unknown";
}

std::vector<std::size_t> control_instants(const MeasuredData& data, double control_period) {
  const std::size_t n = data.t.size();
  require(std::isfinite(control_period) && control_period > 0.0, "control_period", control_period,
          "finite and > 0");
  require(n >= kMinDataSamples && n <= kMaxDataSamples, "data samples", n,
          "within [" + describe(kMinDataSamples) + ", " + describe(kMaxDataSamples) + "]");
  require(data.input.size() == n, "data input samples", data.input.size(), describe(n) + " (as t)");
  require(data.x_p.size() == n, "data x_p samples", data.x_p.size(), describe(n) + " (as t)");
  std::vector<std::size_t> instants(n);
  for (std::size_t i = 0; i < n; ++i) {
    const std::string at = "data sample " + std::to_string(i);
    require(std::isfinite(data.t[i]) && std::isfinite(data.input[i]) && std::isfinite(data.x_p[i]),
            at, "a non-finite value", "finite t, input and x_p");
    require(data.t[i] >= 0.0, at + " t", data.t[i], ">= 0");
    const double ratio = data.t[i] / control_period;
    const double rounded = std::round(ratio);
    require(std::abs(ratio - rounded) <= 1e-9 * std::max(1.0, rounded), at + " t / control_period",
            ratio, "an integer (to 1e-9 relative)");
    require(rounded < 1e15, at + " t / control_period", ratio, "below 1e15");
    instants[i] = static_cast<std::size_t>(rounded);
    if (i > 0) {
      require(instants[i] > instants[i - 1], at + " t", data.t[i],
              "after t of sample " + std::to_string(i - 1) + " = " + describe(data.t[i - 1]) +
                  " by at least one control period");
    }
  }
  return instants;
}

ReplayData make_replay_data(const MeasuredData& data, double control_period) {
  ReplayData r;
  r.mode = data.mode;
  r.instants = control_instants(data, control_period);
  r.input = data.input;
  r.x_p = data.x_p;
  r.t = data.t;
  return r;
}

namespace {

void check_setup(const ReplaySetup& s) {
  require(s.data != nullptr, "replay data", "null", "set");
  validate(SimConfig{s.timing.control_period, s.timing.control_period, s.timing.step});
  require(!s.data->instants.empty(), "replay samples", s.data->instants.size(), ">= 1");
  require(s.data->input.size() == s.data->instants.size() &&
              s.data->x_p.size() == s.data->instants.size(),
          "replay data sizes", describe(s.data->input.size()) + "/" + describe(s.data->x_p.size()),
          describe(s.data->instants.size()) + " each");
  require((s.data->mode == IdentificationMode::closed_loop) == (s.controller != nullptr),
          "replay controller", s.controller != nullptr ? "set" : "null",
          "set exactly for closed-loop data");
}

/// The command at a control instant: the held `u_i` (open loop) or the controller on the held
/// reference (closed loop); `saturated` as the metrics count it.
double command_at(const ReplaySetup& s, const EhaPlant& plant, const EhaPlant::State& x,
                  double held, ControllerState& cstate, bool& saturated) {
  if (s.controller == nullptr) {
    saturated = false;
    return held;
  }
  const double y = EhaPlant::position(x);
  const double v = EhaPlant::velocity(x);
  const double a = plant.acceleration(x);
  // Held reference: x_r' = x_r'' = x_r''' = 0.
  const ControllerInput in{held - y, 0.0 - v, 0.0 - a, 0.0, v, a};
  const ControlOutput out = s.controller->step(in, cstate);
  saturated = std::abs(out.u_unsat) >= s.controller->params().u_max;
  return out.u;
}

std::string stop_message(double xp, double t_hit, SimStatus& status) {
  if (!std::isfinite(xp)) {
    status = SimStatus::diverged;
    return "piston position became non-finite at t = " + std::to_string(t_hit) + " s";
  }
  status = SimStatus::stroke_limit;
  return "piston reached the end stop (|x_p| = " + std::to_string(std::abs(xp)) +
         " m) at t = " + std::to_string(t_hit) + " s";
}

/// One group of at most LaneBlock::kCapacity rigs.
void replay_group(std::span<const EhaPlant* const> plants, const ReplaySetup& s,
                  std::span<ReplayResult> out) {
  const ReplayData& d = *s.data;
  const std::size_t n = plants.size();
  const std::size_t n_sub = steps_per_period(s.timing);
  const double tc = s.timing.control_period;
  const double h = s.timing.step;
  const std::size_t n_last = d.instants.back();

  LaneBlock b;
  b.lanes = n;
  b.steps = n_sub;
  b.h = h;
  b.friction = false;
  std::array<ControllerState, LaneBlock::kCapacity> cstate{};
  std::array<std::optional<MetricsAccumulator>, LaneBlock::kCapacity> metrics;
  std::array<bool, LaneBlock::kCapacity> running{};
  for (std::size_t i = 0; i < LaneBlock::kCapacity; ++i) {
    const EhaPlant& plant = *plants[i < n ? i : 0];  // padding repeats lane 0, inert
    b.plants[i] = &plant;
    put_coefficients(b, i, plant.coefficients());
    put_state(b, i, plant.initial_state());
    b.u[i] = 0.0;
    b.ended[i] = i < n ? 0.0 : 1.0;
    if (i >= n) continue;
    b.friction = b.friction || plant.rig().has_friction();
    running[i] = true;
    out[i] = ReplayResult{};
    metrics[i].emplace(tc, d.instants.size(), std::nullopt);
    if (s.keep_samples) {
      out[i].simulated.reserve(d.instants.size());
      out[i].command.reserve(d.instants.size());
    }
  }
  const auto fail = [&](std::size_t i, SimStatus status, std::string message, double t) {
    out[i].status = status;
    out[i].message = std::move(message);
    out[i].time_reached = t;
    running[i] = false;
    b.ended[i] = 1.0;
    put_state(b, i, b.plants[i]->initial_state());
    b.u[i] = 0.0;
  };

  double held = 0.0;
  std::size_t next = 0;  // the next data sample
  for (std::size_t k = 0; k <= n_last; ++k) {
    const double t = static_cast<double>(k) * tc;
    const bool cancelled = s.cancel && s.cancel->cancelled();
    const bool sampled = d.instants[next] == k;
    if (sampled) held = d.input[next];
    bool any = false;
    for (std::size_t i = 0; i < n; ++i) {
      if (!running[i]) continue;
      if (cancelled) {
        fail(i, SimStatus::cancelled, "cancelled", t);
        continue;
      }
      const EhaPlant::State x = get_state(b, i);
      if (!x.allFinite()) {
        fail(i, SimStatus::diverged,
             "state became non-finite before t = " + std::to_string(t) + " s", t);
        continue;
      }
      bool saturated = false;
      const double u = command_at(s, *b.plants[i], x, held, cstate[i], saturated);
      if (sampled) {
        const double y = EhaPlant::position(x);
        metrics[i]->add(t, y, d.x_p[next] - y, u, saturated);
        if (s.keep_samples) {
          out[i].simulated.push_back(y);
          out[i].command.push_back(u);
        }
      }
      b.u[i] = u;
      any = true;
    }
    if (sampled) ++next;
    if (!any) break;
    if (k == n_last) {
      for (std::size_t i = 0; i < n; ++i)
        if (running[i]) out[i].time_reached = t;
      break;
    }

    detail::advance_lanes(b);

    for (std::size_t i = 0; i < n; ++i) {
      if (!running[i]) continue;
      if (b.ended[i] == 0.0) {
        out[i].plant_steps += n_sub;
        out[i].time_reached = t + tc;
        continue;
      }
      const auto j = static_cast<std::size_t>(b.ended[i]);  // 1-based step that stopped it
      out[i].plant_steps += j;
      const double t_hit = t + static_cast<double>(j) * h;
      SimStatus status = SimStatus::ok;
      std::string message = stop_message(b.x[EhaPlant::kXp][i], t_hit, status);
      fail(i, status, std::move(message), t_hit);
    }
  }
  for (std::size_t i = 0; i < n; ++i) out[i].metrics = metrics[i]->finish();
}

}  // namespace

void replay_lanes(std::span<const EhaPlant* const> plants, const ReplaySetup& setup,
                  std::span<ReplayResult> out) {
  check_setup(setup);
  require(out.size() == plants.size(), "replay result count", out.size(),
          describe(plants.size()) + " (one per rig)");
  for (std::size_t i = 0; i < plants.size(); ++i)
    require(plants[i] != nullptr, "replay rig " + std::to_string(i), "null", "set");
  for (std::size_t first = 0; first < plants.size(); first += LaneBlock::kCapacity) {
    const std::size_t count = std::min(LaneBlock::kCapacity, plants.size() - first);
    replay_group(plants.subspan(first, count), setup, out.subspan(first, count));
  }
}

ReplayResult detail::replay_scalar(const EhaPlant& plant, const ReplaySetup& s) {
  check_setup(s);
  const ReplayData& d = *s.data;
  const std::size_t n_sub = steps_per_period(s.timing);
  const double tc = s.timing.control_period;
  const double h = s.timing.step;
  const std::size_t n_last = d.instants.back();
  ReplayResult r;
  MetricsAccumulator metrics(tc, d.instants.size(), std::nullopt);
  ControllerState cstate;
  EhaPlant::State x = plant.initial_state();
  double held = 0.0;
  std::size_t next = 0;
  for (std::size_t k = 0; k <= n_last; ++k) {
    const double t = static_cast<double>(k) * tc;
    if (s.cancel && s.cancel->cancelled()) {
      r.status = SimStatus::cancelled;
      r.message = "cancelled";
      r.time_reached = t;
      break;
    }
    if (!x.allFinite()) {
      r.status = SimStatus::diverged;
      r.message = "state became non-finite before t = " + std::to_string(t) + " s";
      r.time_reached = t;
      break;
    }
    const bool sampled = d.instants[next] == k;
    if (sampled) held = d.input[next];
    bool saturated = false;
    const double u = command_at(s, plant, x, held, cstate, saturated);
    if (sampled) {
      const double y = EhaPlant::position(x);
      metrics.add(t, y, d.x_p[next] - y, u, saturated);
      if (s.keep_samples) {
        r.simulated.push_back(y);
        r.command.push_back(u);
      }
      ++next;
    }
    if (k == n_last) {
      r.time_reached = t;
      break;
    }
    const auto f = [&plant, u](const EhaPlant::State& z) -> EhaPlant::State {
      return plant.derivative(z, u);
    };
    bool stopped = false;
    for (std::size_t j = 0; j < n_sub; ++j) {
      x = rk4_step(x, h, f);
      ++r.plant_steps;
      if (plant.at_stroke_limit(x) || !std::isfinite(EhaPlant::position(x))) {
        const double t_hit = t + static_cast<double>(j + 1) * h;
        r.message = stop_message(EhaPlant::position(x), t_hit, r.status);
        r.time_reached = t_hit;
        stopped = true;
        break;
      }
    }
    if (stopped) break;
    r.time_reached = t + tc;
  }
  r.metrics = metrics.finish();
  return r;
}

// ---------------------------------------------------------------------------------------------
// IdentificationProblem

IdentificationProblem::IdentificationProblem(RigParams base,
                                             std::vector<IdentifiedDimension> dimensions,
                                             const MeasuredData& data, SimConfig timing,
                                             std::optional<ControllerParams> controller)
    : base_(base), dimensions_(std::move(dimensions)), timing_(timing) {
  require(!dimensions_.empty(), "identified parameters", dimensions_.size(), ">= 1");
  for (std::size_t i = 0; i < dimensions_.size(); ++i) {
    const IdentifiedDimension& d = dimensions_[i];
    const auto p = identifiable_parameter(d.name);
    require(p.has_value(), "identified parameter", d.name, "a rig parameter name but u_max");
    for (std::size_t j = 0; j < i; ++j)
      require(dimensions_[j].name != d.name, "identified parameter " + d.name, "repeated",
              "each parameter at most once");
    require(std::isfinite(d.lower) && std::isfinite(d.upper) && d.lower < d.upper,
            d.name + " bounds", describe(d.lower) + ".." + describe(d.upper),
            "finite, lower < upper");
    if (d.log_scale) require(d.lower > 0.0, d.name + ".lower", d.lower, "> 0 with log_scale");
    members_.push_back(p->member);
  }
  validate(SimConfig{timing_.control_period, timing_.control_period, timing_.step});
  data_ = make_replay_data(data, timing_.control_period);
  require((data_.mode == IdentificationMode::closed_loop) == controller.has_value(),
          "identification controller", controller.has_value() ? "given" : "absent",
          "given exactly for closed-loop data");
  if (controller) controller_.emplace(*controller, timing_.control_period);
}

SearchBox IdentificationProblem::box() const {
  SearchBox box;
  for (const IdentifiedDimension& d : dimensions_) {
    box.lower.push_back(d.log_scale ? std::log10(d.lower) : d.lower);
    box.upper.push_back(d.log_scale ? std::log10(d.upper) : d.upper);
  }
  return box;
}

std::vector<double> IdentificationProblem::values(std::span<const double> x) const {
  require(x.size() == dimensions_.size(), "candidate size", x.size(), describe(dimensions_.size()));
  std::vector<double> v(x.size());
  for (std::size_t i = 0; i < x.size(); ++i)
    v[i] = dimensions_[i].log_scale ? std::pow(10.0, x[i]) : x[i];
  return v;
}

RigParams IdentificationProblem::rig(std::span<const double> x) const {
  const std::vector<double> v = values(x);
  RigParams r = base_;
  for (std::size_t i = 0; i < v.size(); ++i) r.*members_[i] = v[i];
  return r;
}

double IdentificationProblem::span() const {
  return static_cast<double>(data_.instants.back()) * timing_.control_period;
}

std::size_t IdentificationProblem::steps_per_replay() const {
  return data_.instants.back() * steps_per_period(timing_);
}

std::size_t IdentificationProblem::preferred_batch() const {
  return lane_group_width();
}

std::optional<EhaPlant> IdentificationProblem::plant_of(std::span<const double> x,
                                                        std::string& why) const {
  try {
    return EhaPlant(rig(x));
  } catch (const std::invalid_argument& e) {
    // Every value lies in its box; only a combination (e.g. Pr >= Ps) can be unphysical.
    why = std::string("candidate rig is not physical: ") + e.what();
    return std::nullopt;
  }
}

Evaluation IdentificationProblem::cost_of(const ReplayResult& r) const {
  // cost = sqrt(mean_i (x_p_sim(t_i) - x_p_i)^2): the replay's RMSE (Objective{} is rmse alone);
  // a failed replay gets the failure penalty over the span t_last.
  SimResult s;
  s.status = r.status;
  s.message = r.message;
  s.time_reached = r.time_reached;
  s.plant_steps = r.plant_steps;
  s.metrics = r.metrics;
  return evaluate_cost(Objective{}, s, span());
}

ReplayResult IdentificationProblem::replay(std::span<const double> x) const {
  std::string why;
  const std::optional<EhaPlant> plant = plant_of(x, why);
  if (!plant) {
    ReplayResult bad;
    bad.status = SimStatus::diverged;
    bad.message = why;
    return bad;
  }
  ReplaySetup setup{&data_, timing_, controller_ ? &*controller_ : nullptr, std::nullopt, true};
  const EhaPlant* one = &*plant;
  ReplayResult r;
  replay_lanes(std::span(&one, 1), setup, std::span(&r, 1));
  return r;
}

Evaluation IdentificationProblem::evaluate(std::span<const double> x) const {
  const CancelToken never;
  Evaluation e;
  evaluate_batch(x, std::span(&e, 1), never);
  return e;
}

void IdentificationProblem::evaluate_batch(std::span<const double> xs, std::span<Evaluation> out,
                                           const CancelToken& cancel) const {
  const std::size_t d = dimension();
  require(xs.size() == out.size() * d, "candidate buffer size", xs.size(),
          describe(out.size() * d) + " (count x dimension)");
  std::vector<EhaPlant> plants;
  std::vector<std::size_t> slots;
  plants.reserve(out.size());
  for (std::size_t i = 0; i < out.size(); ++i) {
    std::string why;
    std::optional<EhaPlant> p = plant_of(xs.subspan(i * d, d), why);
    if (!p) {
      ReplayResult bad;
      bad.status = SimStatus::diverged;
      bad.message = why;
      out[i] = cost_of(bad);
      continue;
    }
    plants.push_back(std::move(*p));
    slots.push_back(i);
  }
  std::vector<const EhaPlant*> lanes;
  lanes.reserve(plants.size());
  for (const EhaPlant& p : plants) lanes.push_back(&p);
  std::vector<ReplayResult> results(lanes.size());
  ReplaySetup setup{&data_, timing_, controller_ ? &*controller_ : nullptr, cancel, false};
  if (!lanes.empty()) replay_lanes(lanes, setup, results);
  for (std::size_t k = 0; k < slots.size(); ++k) out[slots[k]] = cost_of(results[k]);
}

// ---------------------------------------------------------------------------------------------
// The identification job

IdentificationProblem make_identification_problem(const JobSpec& spec) {
  require(spec.data.has_value(), "identification data", "absent", "the spec's data");
  std::optional<ControllerParams> controller;
  if (spec.data->mode == IdentificationMode::closed_loop) controller = controller_params(spec);
  return IdentificationProblem(spec.plant.rig, spec.tuner.identify, *spec.data, spec.simulation,
                               controller);
}

namespace {
/// The outcome of replaying candidate `x` (or, with no candidate, the spec's own rig).
void finish_outcome(const JobSpec& spec, const IdentificationProblem& problem,
                    const std::optional<std::vector<double>>& x, TuningOutcome& out) {
  IdentificationOutcome id;
  id.mode = problem.data().mode;
  id.samples = problem.data().instants.size();
  id.dimensions = problem.dimensions();
  if (x) {
    id.values = problem.values(*x);
    id.rig = problem.rig(*x);
    id.replay = problem.replay(*x);
  } else {
    // Cancelled before the first iteration: the spec's own values, replayed.
    std::vector<double> own;
    for (const IdentifiedDimension& d : problem.dimensions()) {
      const double v = spec.plant.rig.*(identifiable_parameter(d.name)->member);
      own.push_back(d.log_scale ? std::log10(v) : v);
    }
    id.values = problem.values(own);
    id.rig = spec.plant.rig;
    id.replay = problem.replay(own);
  }
  id.fit_rmse = id.replay.metrics.rmse;
  id.t = problem.data().t;
  id.measured = problem.data().x_p;

  // The result's run: the fitted rig's replay against the measured response (x_r: measured x_p).
  SimulationOutcome& best = out.best;
  best.controller = controller_params(spec);
  best.result.status = id.replay.status;
  best.result.message = id.replay.message;
  best.result.time_reached = id.replay.time_reached;
  best.result.plant_steps = id.replay.plant_steps;
  best.result.metrics = id.replay.metrics;
  const std::size_t reached = id.replay.simulated.size();
  const std::size_t stride = trace_stride(reached, spec.trace_points);
  if (spec.trace_points > 0) {
    for (std::size_t i = 0; i < reached; i += stride) {
      const double measured = id.measured[i];
      const double simulated = id.replay.simulated[i];
      best.result.trace.push_back(TracePoint{
          static_cast<double>(problem.data().instants[i]) * spec.simulation.control_period,
          measured, simulated, id.replay.command[i], measured - simulated});
    }
  }
  SimResult s = best.result;
  s.trace.clear();
  best.evaluation = evaluate_cost(Objective{}, s, problem.span());
  if (id.replay.status != SimStatus::ok) id.fit_rmse = best.evaluation.cost;
  out.identification = std::move(id);
}
}  // namespace

TuningOutcome run_identification(const JobSpec& spec, const TuningControl& control) {
  using Clock = std::chrono::steady_clock;
  const auto start = Clock::now();
  require(spec.tuner.method == TuningMethod::identify, "tuner method", to_string(spec.tuner.method),
          "identify");
  const IdentificationProblem problem = make_identification_problem(spec);
  const ParticleSwarm swarm(spec.tuner.pso, problem.box());
  const BatchEvaluator evaluator(control.threads);
  PsoRunControl run;
  run.observer = control.on_iteration;
  run.cancel = control.cancel;
  run.resume = control.resume;
  run.elapsed_before = control.elapsed_before;
  PolishPhase polish(spec.tuner.polish, run);  // tuner.polish: Nelder-Mead from gbest after
  PsoResult pso = swarm.run(problem, evaluator, run);
  polish.run(problem, evaluator, swarm.box(), pso);
  TuningOutcome out;
  out.method = TuningMethod::identify;
  out.polish = polish.summary();
  out.stop = pso.stop;
  out.history = std::move(pso.history);
  out.evaluations = pso.state.evaluations;
  std::optional<std::vector<double>> x;
  if (pso.state.iteration > 0) {
    const std::span<const double> best = polish.best_position(pso);
    x = std::vector<double>(best.begin(), best.end());
  }
  out.swarm = std::move(pso.state);
  finish_outcome(spec, problem, x, out);
  out.elapsed_seconds =
      control.elapsed_before + std::chrono::duration<double>(Clock::now() - start).count();
  return out;
}

}  // namespace ehatune
