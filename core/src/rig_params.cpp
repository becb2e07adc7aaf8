#include "ehatune/core/rig_params.hpp"

#include <cmath>

#include "check.hpp"

namespace ehatune {

using detail::require;

void validate(const RigParams& r) {
  const auto positive = [](std::string_view name, double v) {
    require(std::isfinite(v) && v > 0.0, name, v, "finite and > 0");
  };
  const auto non_negative = [](std::string_view name, double v) {
    require(std::isfinite(v) && v >= 0.0, name, v, "finite and >= 0");
  };
  positive("Ps", r.Ps);
  non_negative("Pr", r.Pr);
  require(r.Pr < r.Ps, "Pr", r.Pr, "< Ps = " + detail::describe(r.Ps));
  positive("beta", r.beta);
  positive("A", r.A);
  positive("x_s", r.x_s);
  positive("V_line", r.V_line);
  positive("M", r.M);
  non_negative("B", r.B);
  non_negative("K_s", r.K_s);
  positive("w_n", r.w_n);
  positive("zeta", r.zeta);
  positive("K_v", r.K_v);
  positive("u_max", r.u_max);
  non_negative("C_i", r.C_i);
  non_negative("C_e", r.C_e);
  positive("delta", r.delta);
  non_negative("F_c", r.F_c);
  non_negative("F_s", r.F_s);
  positive("v_s", r.v_s);
  positive("v_t", r.v_t);
}

NominalModel derive_nominal(const RigParams& r) {
  const double v_t = 2.0 * (r.V_line + r.A * r.x_s);
  NominalModel n;
  n.a = r.B / r.M;
  n.b = 4.0 * r.beta * r.A * r.A / (v_t * r.M);
  n.c = r.K_v * std::sqrt(r.Ps / 2.0) * n.b / r.A;
  return n;
}

}  // namespace ehatune
