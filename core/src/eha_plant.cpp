#include "ehatune/core/eha_plant.hpp"

#include <cmath>

namespace ehatune {

EhaPlant::EhaPlant(const RigParams& rig) : rig_(rig), delta_sq_(rig.delta * rig.delta) {
  validate(rig_);
}

EhaPlant::State EhaPlant::initial_state() const {
  State x = State::Zero();
  x[kP1] = rig_.Ps / 2.0;
  x[kP2] = rig_.Ps / 2.0;
  return x;
}

double EhaPlant::regularised_root(double dp) const {
  // r(dp) = dp / (dp^2 + delta^2)^(1/4)
  return dp / std::sqrt(std::sqrt(dp * dp + delta_sq_));
}

double EhaPlant::friction(double v) const {
  // F_f = (F_c + (F_s - F_c) exp(-(v/v_s)^2)) tanh(v/v_t)
  if (!rig_.has_friction()) return 0.0;
  const double vs = v / rig_.v_s;
  return (rig_.F_c + (rig_.F_s - rig_.F_c) * std::exp(-vs * vs)) * std::tanh(v / rig_.v_t);
}

double EhaPlant::acceleration(const State& x) const {
  // M v_p' = A (P1 - P2) - B v_p - K_s x_p - F_f(v_p)
  const RigParams& r = rig_;
  return (r.A * (x[kP1] - x[kP2]) - r.B * x[kVp] - r.K_s * x[kXp] - friction(x[kVp])) / r.M;
}

bool EhaPlant::at_stroke_limit(const State& x) const {
  return std::abs(x[kXp]) >= rig_.x_s;
}

EhaPlant::State EhaPlant::derivative(const State& x, double u) const {
  const RigParams& r = rig_;
  const double xv = x[kXv];
  const double vv = x[kVv];
  const double p1 = x[kP1];
  const double p2 = x[kP2];
  const double xp = x[kXp];
  const double vp = x[kVp];

  // Orifice flows: Q1 into chamber 1, Q2 out of chamber 2.
  double q1_in;
  double q2_out;
  if (xv >= 0.0) {
    q1_in = r.K_v * xv * regularised_root(r.Ps - p1);
    q2_out = r.K_v * xv * regularised_root(p2 - r.Pr);
  } else {
    q1_in = r.K_v * xv * regularised_root(p1 - r.Pr);
    q2_out = r.K_v * xv * regularised_root(r.Ps - p2);
  }
  // Leakage: internal q12 = C_i (P1 - P2), external q1 = C_e P1, q2 = C_e P2.
  const double q12 = r.C_i * (p1 - p2);
  // Chamber volumes V1 = V_line + A (x_s + x_p), V2 = V_line + A (x_s - x_p).
  const double v1 = r.V_line + r.A * (r.x_s + xp);
  const double v2 = r.V_line + r.A * (r.x_s - xp);

  State dx;
  // Servo valve: x_v' = v_v, v_v' = w_n^2 (u - x_v) - 2 zeta w_n v_v.
  dx[kXv] = vv;
  dx[kVv] = r.w_n * r.w_n * (u - xv) - 2.0 * r.zeta * r.w_n * vv;
  // P1' = beta/V1 (Q1 - q12 - q1 - A v_p), P2' = beta/V2 (A v_p - Q2 + q12 - q2).
  dx[kP1] = r.beta / v1 * (q1_in - q12 - r.C_e * p1 - r.A * vp);
  dx[kP2] = r.beta / v2 * (r.A * vp - q2_out + q12 - r.C_e * p2);
  // Piston: x_p' = v_p, M v_p' = A (P1 - P2) - B v_p - K_s x_p - F_f(v_p).
  dx[kXp] = vp;
  dx[kVp] = (r.A * (p1 - p2) - r.B * vp - r.K_s * xp - friction(vp)) / r.M;
  return dx;
}

}  // namespace ehatune
