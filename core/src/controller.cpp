#include "ehatune/core/controller.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "check.hpp"

namespace ehatune {

using detail::require;

PidGains to_parallel(const StandardGains& g) {
  const double ki = std::isinf(g.ti) ? 0.0 : g.kp / g.ti;
  return PidGains{g.kp, ki, g.kp * g.td};
}

StandardGains to_standard(const PidGains& g) {
  require(g.kp != 0.0, "kp", g.kp, "non-zero for the standard form");
  const double ti = g.ki == 0.0 ? std::numeric_limits<double>::infinity() : g.kp / g.ki;
  return StandardGains{g.kp, ti, g.kd / g.kp};
}

std::string_view to_string(ControllerType type) {
  switch (type) {
    case ControllerType::pid:
      return "pid";
    case ControllerType::smc_pid:
      return "smc_pid";
  }
  return "unknown";
}

Controller::Controller(const ControllerParams& params, double control_period)
    : params_(params), control_period_(control_period) {
  const auto finite = [](std::string_view name, double v) {
    require(std::isfinite(v), name, v, "a finite number");
  };
  finite("kp", params.gains.kp);
  finite("ki", params.gains.ki);
  finite("kd", params.gains.kd);
  require(std::isfinite(params.u_max) && params.u_max > 0.0, "u_max", params.u_max, "> 0");
  require(std::isfinite(control_period) && control_period > 0.0, "control_period", control_period,
          "> 0");
  if (params.type == ControllerType::smc_pid) {
    require(params.gains.kd > 0.0, "kd", params.gains.kd, "> 0 for the SMC (u_eq divides by kd)");
    require(std::isfinite(params.nominal.c) && params.nominal.c != 0.0, "nominal.c",
            params.nominal.c, "finite and non-zero");
    finite("nominal.a", params.nominal.a);
    finite("nominal.b", params.nominal.b);
    finite("lambda", params.smc.lambda);
    finite("k_s", params.smc.k_s);
    require(std::isfinite(params.smc.phi) && params.smc.phi > 0.0, "phi", params.smc.phi, "> 0");
  }
}

ControlOutput Controller::step(const ControllerInput& in, ControllerState& state) const {
  const PidGains& g = params_.gains;
  double u_unsat;
  if (params_.type == ControllerType::pid) {
    // u = kp e + ki z + kd e'
    u_unsat = g.kp * in.e + g.ki * state.z + g.kd * in.e1;
  } else {
    const NominalModel& n = params_.nominal;
    const SmcParams& smc = params_.smc;
    // s = kp e + ki z + kd e',  s' = kp e' + ki e + kd e''
    const double s = g.kp * in.e + g.ki * state.z + g.kd * in.e1;
    const double s_dot = g.kp * in.e1 + g.ki * in.e + g.kd * in.e2;
    // u_eq = (kp e'' + ki e' + kd (x_r''' + a a_p + b v_p)) / (kd c)
    const double u_eq =
        (g.kp * in.e2 + g.ki * in.e1 + g.kd * (in.r3 + n.a * in.a_p + n.b * in.v_p)) / (g.kd * n.c);
    // u_sw = lambda s + k_s tanh(s'/phi)
    const double u_sw = smc.lambda * s + smc.k_s * std::tanh(s_dot / smc.phi);
    u_unsat = u_eq + u_sw;
  }
  const double u_max = params_.u_max;
  // NaN-safe saturation: a non-finite command holds the valve closed rather than poisoning the
  // plant.
  const double u = std::isnan(u_unsat) ? 0.0 : std::clamp(u_unsat, -u_max, u_max);
  // Clamping anti-windup: skip the integration when saturated in the direction of e.
  const bool winding_up =
      std::abs(u_unsat) > u_max && (u_unsat > 0.0) == (in.e > 0.0) && in.e != 0.0;
  if (!winding_up) state.z += control_period_ * in.e;
  return ControlOutput{u, u_unsat};
}

}  // namespace ehatune
