#include "ehatune/core/eha_plant.hpp"

#include <cmath>

namespace ehatune {

namespace {
EhaPlant::Coefficients fold(const RigParams& r) {
  return EhaPlant::Coefficients{r.Ps,
                                r.Pr,
                                r.K_v,
                                r.C_i,
                                r.C_e,
                                r.A,
                                r.x_s,
                                r.V_line,
                                r.beta,
                                r.B,
                                r.K_s,
                                r.w_n * r.w_n,
                                2.0 * r.zeta * r.w_n,
                                1.0 / r.M,
                                r.delta * r.delta};
}
}  // namespace

EhaPlant::EhaPlant(const RigParams& rig) : rig_(rig), coef_{} {
  validate(rig_);
  coef_ = fold(rig_);
}

EhaPlant::State EhaPlant::initial_state() const {
  State x = State::Zero();
  x[kP1] = rig_.Ps / 2.0;
  x[kP2] = rig_.Ps / 2.0;
  return x;
}

double EhaPlant::regularised_root(double dp) const {
  // r(dp) = dp / (dp^2 + delta^2)^(1/4)
  return dp * inverse_fourth_root(dp * dp + coef_.delta_sq);
}

double EhaPlant::friction(double v) const {
  // F_f = (F_c + (F_s - F_c) exp(-(v/v_s)^2)) tanh(v/v_t)
  if (!rig_.has_friction()) return 0.0;
  const double vs = v / rig_.v_s;
  return (rig_.F_c + (rig_.F_s - rig_.F_c) * std::exp(-vs * vs)) * std::tanh(v / rig_.v_t);
}

double EhaPlant::acceleration(const State& x) const {
  // M v_p' = A (P1 - P2) - B v_p - K_s x_p - F_f(v_p), times the precomputed 1/M.
  const Coefficients& c = coef_;
  return (((c.A * (x[kP1] - x[kP2]) - c.B * x[kVp]) - c.K_s * x[kXp]) - friction(x[kVp])) * c.inv_M;
}

bool EhaPlant::at_stroke_limit(const State& x) const {
  return std::abs(x[kXp]) >= rig_.x_s;
}

EhaPlant::State EhaPlant::derivative(const State& x, double u) const {
  // The lane kernel (lane_kernel.cpp, Derivative) repeats this sequence operation for operation.
  const Coefficients& c = coef_;
  const double xv = x[kXv];
  const double vv = x[kVv];
  const double p1 = x[kP1];
  const double p2 = x[kP2];
  const double xp = x[kXp];
  const double vp = x[kVp];

  // Orifice flows: Q1 into chamber 1, Q2 out of chamber 2; the valve's sign picks the edges.
  const bool forward = xv >= 0.0;
  const double dpa = forward ? c.Ps - p1 : p1 - c.Pr;
  const double dpb = forward ? p2 - c.Pr : c.Ps - p2;
  // Q1 = K_v x_v r(dp_a) = (K_v x_v dp_a) (dp_a^2 + delta^2)^(-1/4), Q2 likewise: the products
  // run beside the root, so only one multiply follows it.
  const double kx = c.K_v * xv;
  const double q1_in = (kx * dpa) * inverse_fourth_root(dpa * dpa + c.delta_sq);
  const double q2_out = (kx * dpb) * inverse_fourth_root(dpb * dpb + c.delta_sq);
  // Leakage: internal q12 = C_i (P1 - P2), external q1 = C_e P1, q2 = C_e P2.
  const double q12 = c.C_i * (p1 - p2);
  // Chamber volumes V1 = V_line + A (x_s + x_p), V2 = V_line + A (x_s - x_p); one division
  // g = beta / (V1 V2) gives beta/V1 = g V2 and beta/V2 = g V1.
  const double v1 = c.V_line + c.A * (c.x_s + xp);
  const double v2 = c.V_line + c.A * (c.x_s - xp);
  const double g = c.beta / (v1 * v2);
  const double avp = c.A * vp;
  // What leaves chamber 1 and what enters chamber 2 besides the orifice flows (exactly A v_p
  // without leakage).
  const double out1 = (q12 + c.C_e * p1) + avp;
  const double in2 = (avp + q12) - c.C_e * p2;

  State dx;
  // Servo valve: x_v' = v_v, v_v' = w_n^2 (u - x_v) - 2 zeta w_n v_v.
  dx[kXv] = vv;
  dx[kVv] = c.w_n_sq * (u - xv) - c.two_zeta_wn * vv;
  // P1' = beta/V1 (Q1 - q12 - q1 - A v_p), P2' = beta/V2 (A v_p - Q2 + q12 - q2).
  dx[kP1] = (g * v2) * (q1_in - out1);
  dx[kP2] = (g * v1) * (in2 - q2_out);
  // Piston: x_p' = v_p, M v_p' = A (P1 - P2) - B v_p - K_s x_p - F_f(v_p).
  dx[kXp] = vp;
  dx[kVp] = (((c.A * (p1 - p2) - c.B * vp) - c.K_s * xp) - friction(vp)) * c.inv_M;
  return dx;
}

}  // namespace ehatune
