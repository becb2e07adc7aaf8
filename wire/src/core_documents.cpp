#include "ehatune/wire/core_documents.hpp"

#include "ehatune/wire/enum_names.hpp"

namespace ehatune::wire {

// The core enums are numbered in the order of their tables (tests/test_result_json.cpp holds
// every core to_string() to the table too).
static_assert(static_cast<std::size_t>(SimStatus::ok) == 0 &&
              static_cast<std::size_t>(SimStatus::cancelled) + 1 == kSimStatusNames.size());
static_assert(static_cast<std::size_t>(ControllerType::pid) == 0 &&
              static_cast<std::size_t>(ControllerType::smc_pid) + 1 == kControllerTypeNames.size());
static_assert(static_cast<std::size_t>(StopReason::iterations) == 0 &&
              static_cast<std::size_t>(StopReason::cancelled) + 1 == kStopReasonNames.size());
static_assert(static_cast<std::size_t>(TuningMethod::identify) + 1 == kTuningMethodNames.size());
static_assert(static_cast<std::size_t>(TuningPhase::polish) + 1 == kPhaseNames.size());
static_assert(static_cast<std::size_t>(PolishStep::shrink) + 1 == kPolishStepNames.size());
static_assert(static_cast<std::size_t>(PolishStop::cancelled) + 1 == kPolishStopNames.size());
static_assert(static_cast<std::size_t>(Aggregate::cvar) + 1 == kAggregateNames.size());
static_assert(static_cast<std::size_t>(ScenarioSource::uncertainty) + 1 ==
              kScenarioSourceNames.size());
static_assert(static_cast<std::size_t>(IdentificationMode::closed_loop) + 1 ==
              kIdentificationModeNames.size());

std::string_view name(SimStatus value) {
  return enum_name(kSimStatusNames, value);
}
std::string_view name(ControllerType value) {
  return enum_name(kControllerTypeNames, value);
}
std::string_view name(StopReason value) {
  return enum_name(kStopReasonNames, value);
}
std::string_view name(TuningMethod value) {
  return enum_name(kTuningMethodNames, value);
}
std::string_view name(TuningPhase value) {
  return enum_name(kPhaseNames, value);
}
std::string_view name(PolishStep value) {
  return enum_name(kPolishStepNames, value);
}
std::string_view name(PolishStop value) {
  return enum_name(kPolishStopNames, value);
}
std::string_view name(Aggregate value) {
  return enum_name(kAggregateNames, value);
}
std::string_view name(ScenarioSource value) {
  return enum_name(kScenarioSourceNames, value);
}
std::string_view name(IdentificationMode value) {
  return enum_name(kIdentificationModeNames, value);
}

std::optional<SimStatus> sim_status_named(std::string_view text) {
  return enum_value<SimStatus>(kSimStatusNames, text);
}
std::optional<ControllerType> controller_type_named(std::string_view text) {
  return enum_value<ControllerType>(kControllerTypeNames, text);
}
std::optional<StopReason> stop_reason_named(std::string_view text) {
  return enum_value<StopReason>(kStopReasonNames, text);
}

// Both sides are numbered by the same table, so the conversions go through the name.
SimStatus to_core(doc::SimStatus value) {
  return *sim_status_named(doc::to_string(value));
}
ControllerType to_core(doc::ControllerType value) {
  return *controller_type_named(doc::to_string(value));
}

PidGains to_core(const doc::PidGains& g) {
  return PidGains{g.kp, g.ki, g.kd};
}
StandardGains to_core(const doc::StandardGains& g) {
  return StandardGains{g.kp, g.ti, g.td};
}
SmcParams to_core(const doc::SmcParams& s) {
  return SmcParams{s.lambda, s.k_s, s.phi};
}

Metrics to_core(const doc::Metrics& m) {
  Metrics out;
  out.rmse = m.rmse;
  out.iae = m.iae;
  out.ise = m.ise;
  out.itae = m.itae;
  out.max_abs_error = m.max_abs_error;
  out.control_effort = m.control_effort;
  out.chattering = m.chattering;
  out.saturation_fraction = m.saturation_fraction;
  out.samples = m.samples;
  out.overshoot_pct = m.overshoot;
  out.rise_time = m.rise_time;
  out.settling_time = m.settling_time;
  out.steady_state_error = m.steady_state_error;
  return out;
}

std::vector<TracePoint> to_core(const std::vector<doc::TracePoint>& trace) {
  std::vector<TracePoint> out;
  out.reserve(trace.size());
  for (const doc::TracePoint& p : trace) out.push_back(TracePoint{p.t, p.x_r, p.x_p, p.u, p.e});
  return out;
}

ZieglerNicholsResult to_core(const doc::ZieglerNichols& zn) {
  ZieglerNicholsResult out;
  out.found = zn.found;
  out.message = zn.message;
  out.ku = zn.ku;
  out.tu = zn.tu;
  out.envelope_slope = zn.envelope_slope.value_or(0.0);
  out.envelope_slope_resolution = zn.envelope_slope_resolution.value_or(0.0);
  out.watch_seconds = zn.watch_seconds.value_or(0.0);
  const auto row = [](const doc::ZieglerNicholsRow& r) {
    ZieglerNicholsRow z;
    z.standard = to_core(r.standard);
    z.parallel = to_core(r.parallel);
    return z;
  };
  out.p = row(zn.p);
  out.pi = row(zn.pi);
  out.pid = row(zn.pid);
  out.simulations = zn.simulations;
  out.plant_steps = static_cast<std::size_t>(zn.plant_steps);
  return out;
}

}  // namespace ehatune::wire
