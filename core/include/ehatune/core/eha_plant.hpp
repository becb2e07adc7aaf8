#pragma once
/// @file eha_plant.hpp
/// The nonlinear electro-hydraulic actuator of MODEL.md (paper eqs. 1-5).

#include <Eigen/Core>

#include "ehatune/core/rig_params.hpp"

namespace ehatune {

/// Nonlinear EHA plant: servo valve (2nd order), orifice flows with a regularised root, chamber
/// pressures, piston. Immutable; the state lives outside, so one plant is shared across threads.
class EhaPlant final {
 public:
  /// `x = [x_v, v_v, P1, P2, x_p, v_p]`: spool position [V-equivalent], spool velocity [V/s],
  /// chamber pressures [Pa], piston position from mid-stroke [m], piston velocity [m/s].
  using State = Eigen::Matrix<double, 6, 1>;
  enum Index { kXv = 0, kVv = 1, kP1 = 2, kP2 = 3, kXp = 4, kVp = 5 };

  /// Validates the rig (throws std::invalid_argument when not physical).
  explicit EhaPlant(const RigParams& rig);

  [[nodiscard]] const RigParams& rig() const { return rig_; }

  /// At rest: `x_v = v_v = x_p = v_p = 0`, `P1 = P2 = Ps/2`.
  [[nodiscard]] State initial_state() const;

  /// State derivative `x' = f(x, u)` for a held command `u` [V] (already saturated).
  [[nodiscard]] State derivative(const State& x, double u) const;

  /// Piston position `x_p` [m].
  [[nodiscard]] static double position(const State& x) { return x[kXp]; }
  /// Piston velocity `v_p` [m/s].
  [[nodiscard]] static double velocity(const State& x) { return x[kVp]; }
  /// Piston acceleration `a_p = v_p'` from the piston equation [m/s^2].
  [[nodiscard]] double acceleration(const State& x) const;
  /// `|x_p| >= x_s` means the piston has reached an end stop.
  [[nodiscard]] bool at_stroke_limit(const State& x) const;
  /// Half stroke [m].
  [[nodiscard]] double stroke_limit() const { return rig_.x_s; }

  /// Regularised signed root `r(dp) = dp / (dp^2 + delta^2)^(1/4)`.
  [[nodiscard]] double regularised_root(double dp) const;
  /// Friction `F_f = (F_c + (F_s - F_c) exp(-(v/v_s)^2)) tanh(v/v_t)` [N].
  [[nodiscard]] double friction(double v) const;

 private:
  RigParams rig_;
  double delta_sq_;
};

}  // namespace ehatune
