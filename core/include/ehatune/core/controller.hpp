#pragma once
/// @file controller.hpp
/// The discrete controllers of docs/model.md: parallel PID and the sliding-mode controller with a
/// PID sliding surface (paper eqs. 7, 10, 12, 18), with saturation and clamping anti-windup. The
/// controller is immutable; its integral term lives in ControllerState.

#include <string_view>

#include "ehatune/core/rig_params.hpp"

namespace ehatune {

/// PID gains in parallel form: `u = kp e + ki z + kd e'`.
struct PidGains {
  double kp = 0.0;  ///< [V/m]
  double ki = 0.0;  ///< [V/(m s)]
  double kd = 0.0;  ///< [V s/m]
};

/// PID gains in standard form: `kp (e + z/ti + td e')`.
struct StandardGains {
  double kp = 0.0;  ///< [V/m]
  double ti = 0.0;  ///< integral time [s]; infinity means no integral action
  double td = 0.0;  ///< derivative time [s]
};

/// `ki = kp/ti`, `kd = kp td` (ti = infinity gives ki = 0).
[[nodiscard]] PidGains to_parallel(const StandardGains& g);
/// `ti = kp/ki` (infinity when ki = 0), `td = kd/kp`. Throws when kp = 0.
[[nodiscard]] StandardGains to_standard(const PidGains& g);

enum class ControllerType { pid, smc_pid };
[[nodiscard]] std::string_view to_string(ControllerType type);

/// Switching part of the SMC: `u_sw = lambda s + k_s tanh(s'/phi)`.
struct SmcParams {
  double lambda = 10.0;  ///< [1/s]-like proportional reaching gain
  double k_s = 10.0;     ///< switching gain [V]
  double phi = 15.0;     ///< boundary layer of the tanh
};

/// Everything a controller needs; an immutable value.
struct ControllerParams {
  ControllerType type = ControllerType::pid;
  PidGains gains{};
  SmcParams smc{};
  NominalModel nominal{};  ///< (a, b, c) used by the SMC's equivalent control
  double u_max = 10.0;     ///< saturation [V]
};

/// What the controller reads at a sample `t_k`: the reference with its derivatives and the
/// measured piston state.
struct ControllerInput {
  double e = 0.0;    ///< x_r - x_p [m]
  double e1 = 0.0;   ///< x_r' - v_p [m/s]
  double e2 = 0.0;   ///< x_r'' - a_p [m/s^2]
  double r3 = 0.0;   ///< x_r''' [m/s^3]
  double v_p = 0.0;  ///< piston velocity [m/s]
  double a_p = 0.0;  ///< piston acceleration [m/s^2]
};

/// Mutable controller state: the integral `z = sum T_c e_k` (starts at 0).
struct ControllerState {
  double z = 0.0;
};

/// One control sample's output.
struct ControlOutput {
  double u = 0.0;        ///< saturated command sent to the valve [V]
  double u_unsat = 0.0;  ///< command before saturation [V]
};

/// Discrete PID or SMC-PID controller with sample period `T_c`.
class Controller final {
 public:
  /// Throws std::invalid_argument when the parameters are unusable (non-finite gains, u_max <= 0,
  /// SMC with kd = 0 or c = 0, phi <= 0, T_c <= 0).
  Controller(const ControllerParams& params, double control_period);

  [[nodiscard]] const ControllerParams& params() const { return params_; }
  [[nodiscard]] double control_period() const { return control_period_; }

  /// Computes `u_k` and then advances the integral:
  /// - PID: `u = kp e + ki z + kd e'`;
  /// - SMC: `s = kp e + ki z + kd e'`, `s' = kp e' + ki e + kd e''`,
  ///   `u_eq = (kp e'' + ki e' + kd (x_r''' + a a_p + b v_p)) / (kd c)`,
  ///   `u_sw = lambda s + k_s tanh(s'/phi)`, `u = u_eq + u_sw`;
  /// - saturation to `[-u_max, u_max]`;
  /// - `z += T_c e`, skipped when `|u_unsat| > u_max` and `u_unsat` has the sign of `e`.
  [[nodiscard]] ControlOutput step(const ControllerInput& in, ControllerState& state) const;

 private:
  ControllerParams params_;
  double control_period_;
};

}  // namespace ehatune
