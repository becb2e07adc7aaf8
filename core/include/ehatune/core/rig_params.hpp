#pragma once
/// @file rig_params.hpp
/// The reference EHA rig of docs/model.md as an immutable value, and the nominal third-order model
/// derived from it (paper eq. 12).

#include <numbers>

namespace ehatune {

/// Every physical parameter of the nonlinear EHA plant. Defaults are docs/model.md's reference rig.
/// SI units throughout.
struct RigParams {
  double Ps = 10e6;                             ///< supply pressure [Pa]
  double Pr = 0.0;                              ///< return pressure [Pa]
  double beta = 7e8;                            ///< effective bulk modulus [Pa]
  double A = 5.5e-4;                            ///< piston area, both sides [m^2]
  double x_s = 0.1;                             ///< half stroke [m]
  double V_line = 1.0e-4;                       ///< line + dead volume per chamber [m^3]
  double M = 50.0;                              ///< moving mass [kg]
  double B = 4000.0;                            ///< viscous damping [N s/m]
  double K_s = 0.0;                             ///< load spring [N/m]
  double w_n = 2.0 * std::numbers::pi * 100.0;  ///< servo-valve natural frequency [rad/s]
  double zeta = 0.7;                            ///< servo-valve damping ratio [-]
  double K_v = 1.2e-8;                          ///< valve flow gain [m^3/(s V Pa^0.5)]
  double u_max = 10.0;                          ///< command saturation [V]
  double C_i = 0.0;                             ///< internal leakage coefficient [m^3/(s Pa)]
  double C_e = 0.0;                             ///< external leakage coefficient [m^3/(s Pa)]
  double delta = 1e4;                           ///< orifice regularisation pressure [Pa]
  double F_c = 0.0;                             ///< Coulomb friction [N]
  double F_s = 0.0;                             ///< static (stiction) friction [N]
  double v_s = 0.01;                            ///< Stribeck velocity [m/s]
  double v_t = 0.001;                           ///< friction tanh smoothing velocity [m/s]

  /// True when the friction model contributes (F_c or F_s non-zero).
  [[nodiscard]] bool has_friction() const { return F_c != 0.0 || F_s != 0.0; }
};

/// Throws std::invalid_argument naming the parameter, its value and the expected range when the
/// rig is not physical (e.g. non-positive mass, Ps <= Pr, negative leakage).
void validate(const RigParams& rig);

/// Nominal third-order model `x_p''' = -a x_p'' - b x_p' + c u` (paper eq. 12; A_p, B_p, C_n).
struct NominalModel {
  double a = 0.0;  ///< [1/s]
  double b = 0.0;  ///< [1/s^2]
  double c = 0.0;  ///< [m/(V s^3)]
};

/// Derived at mid-stroke, no load, valve dynamics ignored (docs/model.md):
/// `a = B/M`, `b = 4 beta A^2 / (V_t M)` with `V_t = 2 (V_line + A x_s)`,
/// `c = K_v sqrt(Ps/2) b / A`.
[[nodiscard]] NominalModel derive_nominal(const RigParams& rig);

}  // namespace ehatune
