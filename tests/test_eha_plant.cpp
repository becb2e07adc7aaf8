// EhaPlant and RigParams (MODEL.md "Plant" and "Reference rig parameters").

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <string>
#include <vector>

#include "ehatune/core/eha_plant.hpp"
#include "ehatune/core/rig_params.hpp"
#include "ehatune/core/rk4.hpp"

namespace {

using ehatune::EhaPlant;
using ehatune::RigParams;
using State = EhaPlant::State;

/// Advances `x` by `steps` RK4 steps of size h under the held command u.
State advance(const EhaPlant& plant, State x, double u, double h, int steps) {
  const auto f = [&plant, u](const State& s) -> State { return plant.derivative(s, u); };
  for (int i = 0; i < steps; ++i) x = ehatune::rk4_step(x, h, f);
  return x;
}

constexpr double kH = 1e-5;  // MODEL.md's RK4 step

// (a) Small-signal velocity gain. In steady motion Q1 = A v = Q2 and A (P1 - P2) = B v, so
// P1 + P2 = Ps and v = K_v u sqrt((Ps - dP)/2) / A: the nominal c/b = K_v sqrt(Ps/2)/A times
// sqrt(1 - dP/Ps) (dP = B v / A ~ 1.8e4 Pa at 0.05 V, a 0.09 % effect) and the regularisation
// factor (1 + (delta/dp)^2)^(-1/4) ~ 1 - 1e-6.
TEST(EhaPlant, SmallSignalVelocityGainMatchesNominalModel) {
  const RigParams rig;
  const EhaPlant plant(rig);
  const ehatune::NominalModel nominal = ehatune::derive_nominal(rig);
  const double u = 0.05;
  // The slowest mode (a/2 = 40 1/s decay) has died out by 0.4 s; check steadiness to 1e-5.
  const State x_04 = advance(plant, plant.initial_state(), u, kH, 40000);
  const State x_05 = advance(plant, x_04, u, kH, 10000);
  const double v = EhaPlant::velocity(x_05);
  EXPECT_NEAR(v, EhaPlant::velocity(x_04), 1e-5 * std::abs(v)) << "velocity not steady";
  const double gain = v / u;
  const double nominal_gain = nominal.c / nominal.b;
  EXPECT_NEAR(nominal_gain, rig.K_v * std::sqrt(rig.Ps / 2.0) / rig.A, 1e-12 * nominal_gain);
  EXPECT_NEAR(gain, nominal_gain, 0.02 * nominal_gain);
  std::printf("measured: velocity gain %.6g m/(V s), nominal c/b %.6g (ratio %.6f)\n", gain,
              nominal_gain, gain / nominal_gain);
}

// (b) Hydraulic natural frequency. With the valve closed the linearised piston obeys
// v'' + a v' + b v = 0 (a = B/M, b = 4 beta A^2 / (V_t M)): a damped oscillation with
// sigma = a/2, w_d = sqrt(b - sigma^2), so w_n = sqrt(w_d^2 + sigma^2) = sqrt(b).
TEST(EhaPlant, HydraulicNaturalFrequencyMatchesNominalModel) {
  const RigParams rig;
  const EhaPlant plant(rig);
  const ehatune::NominalModel nominal = ehatune::derive_nominal(rig);
  State x = plant.initial_state();
  x[EhaPlant::kVp] = 1e-3;  // small: piston displacement ~ v/w ~ 4 um

  std::vector<double> zero_crossings;  // interpolated times of v = 0
  std::vector<double> peaks;           // |v| at successive positive maxima
  std::vector<double> peak_times;
  const auto f = [&plant](const State& s) -> State { return plant.derivative(s, 0.0); };
  double v_prev2 = 0.0;
  double v_prev = EhaPlant::velocity(x);
  for (int k = 1; k <= 10000; ++k) {  // 0.1 s, ~3.7 periods
    x = ehatune::rk4_step(x, kH, f);
    const double v = EhaPlant::velocity(x);
    if ((v_prev > 0.0) != (v > 0.0)) {
      zero_crossings.push_back(kH * (k - 1 + v_prev / (v_prev - v)));
    }
    if (k >= 2 && v_prev > v_prev2 && v_prev >= v && v_prev > 0.0) {
      // parabola through the three samples around the maximum
      const double curvature = v_prev2 - 2.0 * v_prev + v;
      const double offset = 0.5 * (v_prev2 - v) / curvature;
      peaks.push_back(v_prev - 0.25 * (v_prev2 - v) * offset);
      peak_times.push_back(kH * (k - 1 + offset));
    }
    v_prev2 = v_prev;
    v_prev = v;
  }
  ASSERT_GE(zero_crossings.size(), 6U);
  ASSERT_GE(peaks.size(), 3U);
  // Zero crossings are half a damped period apart.
  const double half_periods = static_cast<double>(zero_crossings.size() - 1);
  const double t_d = 2.0 * (zero_crossings.back() - zero_crossings.front()) / half_periods;
  const double w_d = 2.0 * std::numbers::pi / t_d;
  // Successive maxima one period apart: ratio exp(-sigma T_d).
  const double cycles = static_cast<double>(peaks.size() - 1);
  const double sigma = std::log(peaks.front() / peaks.back()) / (cycles * t_d);
  const double w_n = std::sqrt(w_d * w_d + sigma * sigma);
  EXPECT_NEAR(w_n, std::sqrt(nominal.b), 0.02 * std::sqrt(nominal.b));
  EXPECT_NEAR(sigma, nominal.a / 2.0, 0.05 * nominal.a / 2.0);
  std::printf("measured: w_n %.8g rad/s vs sqrt(b) %.8g (ratio %.8f); sigma %.8g vs a/2 %.5g\n",
              w_n, std::sqrt(nominal.b), w_n / std::sqrt(nominal.b), sigma, nominal.a / 2.0);
}

// (c) Valve closed, no leakage, piston at rest: every flow is zero, so x' = 0 exactly.
TEST(EhaPlant, ClosedValveHoldsPressuresWithoutLeakage) {
  const EhaPlant plant{RigParams{}};
  EXPECT_TRUE(plant.derivative(plant.initial_state(), 0.0).isZero(0.0));
  State x = plant.initial_state();
  x[EhaPlant::kP1] = 6.5e6;
  x[EhaPlant::kP2] = 6.5e6;
  EXPECT_TRUE(plant.derivative(x, 0.0).isZero(0.0));
  const State later = advance(plant, x, 0.0, kH, 10000);
  EXPECT_NEAR(later[EhaPlant::kP1], 6.5e6, 1e-9 * 6.5e6);
  EXPECT_NEAR(later[EhaPlant::kP2], 6.5e6, 1e-9 * 6.5e6);
  EXPECT_EQ(EhaPlant::velocity(later), 0.0);
  EXPECT_EQ(EhaPlant::position(later), 0.0);
}

// (d) Internal leakage: with the piston at rest, (P1 - P2)' = -beta C_i (P1 - P2) (1/V1 + 1/V2).
// A load spring keeps part of P1 - P2 for ever without leakage (the piston settles where
// A dP = K_s x_p); with C_i > 0 it bleeds to 0.
TEST(EhaPlant, InternalLeakageEqualisesChamberPressures) {
  RigParams rig;
  rig.K_s = 1e6;  // comparable to the hydraulic stiffness 4 beta A^2 / V_t ~ 2.7e6 N/m
  rig.C_i = 1e-11;
  const EhaPlant leaky(rig);
  State x = leaky.initial_state();
  x[EhaPlant::kP1] = 6e6;
  x[EhaPlant::kP2] = 4e6;
  const double dp0 = 2e6;

  const State dx = leaky.derivative(x, 0.0);
  const double v0 = rig.V_line + rig.A * rig.x_s;
  const double expected_rate = -rig.beta * rig.C_i * dp0 * 2.0 / v0;
  EXPECT_NEAR(dx[EhaPlant::kP1] - dx[EhaPlant::kP2], expected_rate,
              1e-12 * std::abs(expected_rate));

  const State end_leaky = advance(leaky, x, 0.0, kH, 50000);  // 0.5 s
  EXPECT_LT(std::abs(end_leaky[EhaPlant::kP1] - end_leaky[EhaPlant::kP2]), 1e-3 * dp0);

  RigParams tight = rig;
  tight.C_i = 0.0;
  const EhaPlant sealed(tight);
  const State end_sealed = advance(sealed, x, 0.0, kH, 50000);
  EXPECT_GT(std::abs(end_sealed[EhaPlant::kP1] - end_sealed[EhaPlant::kP2]), 0.1 * dp0);
}

// (d) External leakage: symmetric chambers at rest stay symmetric, P' = -(beta C_e / V0) P, so both
// pressures decay as P0 exp(-beta C_e t / V0).
TEST(EhaPlant, ExternalLeakageDrainsBothChambers) {
  RigParams rig;
  const double v0 = rig.V_line + rig.A * rig.x_s;
  const double rate = 10.0;  // [1/s]
  rig.C_e = rate * v0 / rig.beta;
  const EhaPlant plant(rig);
  const State x0 = plant.initial_state();
  const State x = advance(plant, x0, 0.0, kH, 20000);  // 0.2 s
  const double p0 = rig.Ps / 2.0;
  const double expected = p0 * std::exp(-rate * 0.2);
  EXPECT_LT(x[EhaPlant::kP1], 0.2 * p0);
  EXPECT_EQ(x[EhaPlant::kP1], x[EhaPlant::kP2]);
  // RK4 relative error ~ t h^4 rate^5 / 120 ~ 2e-19: rounding dominates.
  EXPECT_NEAR(x[EhaPlant::kP1], expected, 1e-9 * expected);
}

// (e) MODEL.md: a = 80 1/s, b = 5.4645e4 1/s^2, c = 2.666e3 m/(V s^3).
TEST(RigParams, NominalModelOfReferenceRig) {
  const ehatune::NominalModel n = ehatune::derive_nominal(RigParams{});
  EXPECT_NEAR(n.a, 80.0, 1e-12 * 80.0);
  EXPECT_NEAR(n.b, 5.4645e4, 1e-4 * 5.4645e4);
  EXPECT_NEAR(n.c, 2.666e3, 5e-4 * 2.666e3);
}

// (f) r(dp) = dp (dp^2 + delta^2)^(-1/4) = sign(dp) sqrt|dp| (1 + q)^(-1/4), q = (delta/dp)^2, and
// 0 <= 1 - (1 + q)^(-1/4) <= q/4: the relative error is at most delta^2 / (4 dp^2).
TEST(EhaPlant, RegularisedRootIsSignedSquareRootAwayFromZero) {
  const RigParams rig;
  const EhaPlant plant(rig);
  for (double dp : {1e5, 3.3e5, 1e6, 5e6, 1e7}) {
    for (double sign : {1.0, -1.0}) {
      const double r = plant.regularised_root(sign * dp);
      const double root = sign * std::sqrt(dp);
      const double bound = rig.delta * rig.delta / (4.0 * dp * dp);
      EXPECT_LE(std::abs(r - root) / std::sqrt(dp), bound + 1e-15) << "dp = " << sign * dp;
      EXPECT_LE(std::abs(r), std::sqrt(dp)) << "dp = " << sign * dp;
    }
  }
  EXPECT_EQ(plant.regularised_root(0.0), 0.0);
  for (double dp : {1.0, 1e3, 1e4, 2.5e5, 7e6}) {
    EXPECT_EQ(plant.regularised_root(-dp), -plant.regularised_root(dp)) << "dp = " << dp;
  }
  // Smooth through zero: slope 1/sqrt(delta) there.
  const double tiny = 1e-3;
  EXPECT_NEAR(plant.regularised_root(tiny) / tiny, 1.0 / std::sqrt(rig.delta), 1e-9);
}

// (g) F_f = (F_c + (F_s - F_c) exp(-(v/v_s)^2)) tanh(v/v_t); off by default.
TEST(EhaPlant, FrictionOffByDefaultAndMatchesFormula) {
  const EhaPlant frictionless{RigParams{}};
  for (double v : {-1.0, -1e-3, 0.0, 1e-4, 0.5}) EXPECT_EQ(frictionless.friction(v), 0.0);

  RigParams rig;
  rig.F_c = 100.0;
  rig.F_s = 150.0;
  rig.v_s = 0.01;
  rig.v_t = 0.001;
  ASSERT_TRUE(rig.has_friction());
  const EhaPlant plant(rig);
  for (double v : {-0.2, -0.01, -1e-3, 0.0, 2e-4, 1e-3, 5e-3, 0.02, 1.0}) {
    const double expected =
        (rig.F_c + (rig.F_s - rig.F_c) * std::exp(-(v / rig.v_s) * (v / rig.v_s))) *
        std::tanh(v / rig.v_t);
    EXPECT_NEAR(plant.friction(v), expected, 1e-12 * std::max(1.0, std::abs(expected)))
        << "v = " << v;
  }
  EXPECT_NEAR(plant.friction(1.0), rig.F_c, 1e-9);  // Coulomb level far from zero
  // The piston equation includes it: M v_p' = A (P1 - P2) - B v - K_s x - F_f(v).
  State x = plant.initial_state();
  x[EhaPlant::kVp] = 0.005;
  const double a_expected = (-rig.B * 0.005 - plant.friction(0.005)) / rig.M;
  EXPECT_NEAR(plant.acceleration(x), a_expected, 1e-12 * std::abs(a_expected));
  EXPECT_EQ(plant.derivative(x, 0.0)[EhaPlant::kVp], plant.acceleration(x));
}

/// The std::invalid_argument message of validate(rig), or "" when it does not throw.
std::string validation_message(const RigParams& rig) {
  try {
    ehatune::validate(rig);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

// (h) validate names the parameter and its value.
TEST(RigParams, ValidateNamesTheOffendingParameter) {
  EXPECT_NO_THROW(ehatune::validate(RigParams{}));
  RigParams rig;
  rig.M = -1.0;
  const std::string m = validation_message(rig);
  EXPECT_NE(m.find("M"), std::string::npos) << m;
  EXPECT_NE(m.find("-1"), std::string::npos) << m;
  EXPECT_THROW(EhaPlant{rig}, std::invalid_argument);

  const auto expect_named = [](RigParams r, const std::string& name) {
    const std::string msg = validation_message(r);
    EXPECT_EQ(msg.rfind(name + " = ", 0), 0U) << "expected '" << name << "' first in: " << msg;
  };
  RigParams bad;
  bad.beta = 0.0;
  expect_named(bad, "beta");
  bad = RigParams{};
  bad.C_i = -1e-12;
  expect_named(bad, "C_i");
  bad = RigParams{};
  bad.Pr = 2e7;  // above Ps
  expect_named(bad, "Pr");
  bad = RigParams{};
  bad.K_v = std::numeric_limits<double>::quiet_NaN();
  expect_named(bad, "K_v");
  bad = RigParams{};
  bad.delta = std::numeric_limits<double>::infinity();
  expect_named(bad, "delta");
}

}  // namespace
