#pragma once
/// @file eha_plant.hpp
/// The nonlinear electro-hydraulic actuator of docs/model.md (paper eqs. 1-5).

#include <Eigen/Core>
#include <bit>
#include <cstdint>

#include "ehatune/core/rig_params.hpp"

namespace ehatune {

/// `x^(-1/4)` for a normal, positive `x`, by mul/add/sub only (no sqrt, no division), so that
/// the lane kernel (core/src/lane_kernel.cpp) computes the very same bits in every SIMD target:
/// an initial guess from the exponent bits, `bits(y0) = K - (bits(x) >> 2)` (relative error at
/// most 3.2e-2 with this K), then four Newton steps for `y^-4 = x`,
/// `y <- y (1.25 - 0.25 x y^4)`, evaluated as `1.25 y + (-0.25 x y) y^4` (each step squares the
/// relative error times about 2.5; four dependent operations per step). Measured
/// against `1/sqrt(sqrt(x))` over whole exponent periods: at most 3.4e-16 relative (1.5 ulp),
/// tests/test_lane_engine.cpp checks it. Zero, subnormal, infinite or NaN `x` give garbage or NaN
/// (the plant only passes `dp^2 + delta^2 >= delta^2`, normal unless delta < 1e-154 Pa).
[[nodiscard]] inline double inverse_fourth_root(double x) {
  constexpr std::uint64_t kMagic = 0x4feb0a3d70a3d800ULL;  // 1.25 (1023 - 0.048) 2^52
  double y = std::bit_cast<double>(kMagic - (std::bit_cast<std::uint64_t>(x) >> 2));
  const double xq = -0.25 * x;
  for (int i = 0; i < 4; ++i) {
    // y (1.25 - 0.25 x y^4) as 1.25 y + (-0.25 x y) y^4: four dependent operations, not five.
    const double y2 = y * y;
    const double b = xq * y;
    const double a = 1.25 * y;
    const double y4 = y2 * y2;
    y = a + b * y4;
  }
  return y;
}

/// Nonlinear EHA plant: servo valve (2nd order), orifice flows with a regularised root, chamber
/// pressures, piston. Immutable; the state lives outside, so one plant is shared across threads.
///
/// The derivative is written as one fixed sequence of exactly rounded `+ - * /` on precomputed
/// coefficients (Coefficients), which the lane kernel repeats operation for operation: a lane's
/// trajectory is bit-identical to this scalar code's. Per derivative: one division
/// (`beta / (V1 V2)`, shared by both chambers), two regularised roots by inverse_fourth_root,
/// `1/M` precomputed; the friction's exp/tanh (libm) only when the rig has friction.
class EhaPlant final {
 public:
  /// The rig folded into the constants the derivative multiplies by (SI units; the lane kernel
  /// loads them per lane, so lanes may carry different rigs).
  struct Coefficients {
    double Ps, Pr, K_v, C_i, C_e, A, x_s, V_line, beta, B, K_s;
    double w_n_sq;       ///< w_n^2 [1/s^2]
    double two_zeta_wn;  ///< 2 zeta w_n [1/s]
    double inv_M;        ///< 1/M [1/kg]
    double delta_sq;     ///< delta^2 [Pa^2]
  };

  /// `x = [x_v, v_v, P1, P2, x_p, v_p]`: spool position [V-equivalent], spool velocity [V/s],
  /// chamber pressures [Pa], piston position from mid-stroke [m], piston velocity [m/s].
  using State = Eigen::Matrix<double, 6, 1>;
  enum Index { kXv = 0, kVv = 1, kP1 = 2, kP2 = 3, kXp = 4, kVp = 5 };

  /// Validates the rig (throws std::invalid_argument when not physical).
  explicit EhaPlant(const RigParams& rig);

  [[nodiscard]] const RigParams& rig() const { return rig_; }
  [[nodiscard]] const Coefficients& coefficients() const { return coef_; }

  /// At rest: `x_v = v_v = x_p = v_p = 0`, `P1 = P2 = Ps/2`.
  [[nodiscard]] State initial_state() const;

  /// State derivative `x' = f(x, u)` for a held command `u` [V] (already saturated), the
  /// equations of docs/model.md in this operation order (the lane kernel's):
  /// `x_v' = v_v`, `v_v' = w_n^2 (u - x_v) - (2 zeta w_n) v_v`;
  /// `dp_a, dp_b = (Ps - P1, P2 - Pr)` when `x_v >= 0`, else `(P1 - Pr, Ps - P2)`;
  /// `Q1 = ((K_v x_v) dp_a) (dp_a^2 + delta^2)^(-1/4)` (that is `K_v x_v r(dp_a)`), `Q2` with
  /// `dp_b` likewise, `q12 = C_i (P1 - P2)`;
  /// `V1 = V_line + A (x_s + x_p)`, `V2 = V_line + A (x_s - x_p)`, `g = beta / (V1 V2)`;
  /// `P1' = (g V2) (Q1 - ((q12 + C_e P1) + A v_p))`,
  /// `P2' = (g V1) (((A v_p + q12) - C_e P2) - Q2)` (the orifice flows, at the end of the longest
  /// dependency chain, enter last; without leakage the brackets are exactly `A v_p`);
  /// `x_p' = v_p`, `v_p' = (((A (P1 - P2) - B v_p) - K_s x_p) - F_f(v_p)) (1/M)`.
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

  /// Regularised signed root `r(dp) = dp / (dp^2 + delta^2)^(1/4)`, computed as
  /// `dp inverse_fourth_root(dp dp + delta^2)`.
  [[nodiscard]] double regularised_root(double dp) const;
  /// Friction `F_f = (F_c + (F_s - F_c) exp(-(v/v_s)^2)) tanh(v/v_t)` [N].
  [[nodiscard]] double friction(double v) const;

 private:
  RigParams rig_;
  Coefficients coef_;
};

}  // namespace ehatune
