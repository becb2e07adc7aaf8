// Controller (MODEL.md "Closed loop"): PID and SMC-PID laws, saturation, clamping anti-windup,
// standard/parallel gain forms.

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "ehatune/core/controller.hpp"
#include "ehatune/core/rig_params.hpp"

namespace {

using ehatune::Controller;
using ehatune::ControllerInput;
using ehatune::ControllerParams;
using ehatune::ControllerState;
using ehatune::ControllerType;
using ehatune::ControlOutput;
using ehatune::PidGains;
using ehatune::StandardGains;

constexpr double kTc = 1e-3;

ControllerParams pid(double kp, double ki, double kd, double u_max = 10.0) {
  ControllerParams p;
  p.type = ControllerType::pid;
  p.gains = PidGains{kp, ki, kd};
  p.u_max = u_max;
  return p;
}

ControllerInput input(double e, double e1) {
  ControllerInput in;
  in.e = e;
  in.e1 = e1;
  return in;
}

TEST(Controller, PidLawAndIntegralUpdate) {
  // u = kp e + ki z + kd e', then z += T_c e.
  const Controller c(pid(500.0, 2e4, 3.0), kTc);
  ControllerState st{2e-5};
  const ControlOutput out = c.step(input(0.004, -0.1), st);
  const double expected = 500.0 * 0.004 + 2e4 * 2e-5 + 3.0 * -0.1;  // 2 + 0.4 - 0.3 = 2.1
  EXPECT_NEAR(out.u_unsat, expected, 1e-14);
  EXPECT_EQ(out.u, out.u_unsat);
  EXPECT_NEAR(st.z, 2e-5 + kTc * 0.004, 1e-18);

  // The integral enters the next sample's command.
  const ControlOutput next = c.step(input(0.0, 0.0), st);
  EXPECT_NEAR(next.u, 2e4 * (2e-5 + kTc * 0.004), 1e-12);
  EXPECT_NEAR(st.z, 2e-5 + kTc * 0.004, 1e-18);  // e = 0 adds nothing
}

TEST(Controller, IntegralAccumulatesTcTimesError) {
  const Controller c(pid(1.0, 1.0, 0.0), 2e-3);
  ControllerState st;
  double sum = 0.0;
  for (int k = 0; k < 50; ++k) {
    const double e = 0.01 * std::sin(0.3 * k);
    (void)c.step(input(e, 0.0), st);
    sum += 2e-3 * e;
  }
  EXPECT_NEAR(st.z, sum, 1e-15);
}

TEST(Controller, SaturatesToUmax) {
  const Controller c(pid(1000.0, 0.0, 0.0, 10.0), kTc);
  ControllerState st;
  ControlOutput out = c.step(input(0.05, 0.0), st);
  EXPECT_EQ(out.u, 10.0);
  EXPECT_NEAR(out.u_unsat, 50.0, 1e-12);
  out = c.step(input(-0.05, 0.0), st);
  EXPECT_EQ(out.u, -10.0);
  EXPECT_NEAR(out.u_unsat, -50.0, 1e-12);
  out = c.step(input(0.009, 0.0), st);  // inside the limits: untouched
  EXPECT_NEAR(out.u, 9.0, 1e-12);
}

TEST(Controller, ClampingAntiWindupFreezesIntegralWhenSaturatedWithError) {
  const Controller c(pid(1000.0, 100.0, 0.0, 10.0), kTc);
  // Saturated high with e > 0: winding up, z frozen.
  ControllerState st{0.5};
  ControlOutput out = c.step(input(0.02, 0.0), st);  // 20 + 50 = 70 > 10
  EXPECT_EQ(out.u, 10.0);
  EXPECT_EQ(st.z, 0.5);
  // Saturated low with e < 0: frozen too.
  st.z = -0.5;
  out = c.step(input(-0.02, 0.0), st);
  EXPECT_EQ(out.u, -10.0);
  EXPECT_EQ(st.z, -0.5);
}

TEST(Controller, ClampingAntiWindupIntegratesWhenSaturatedAgainstError) {
  const Controller c(pid(1000.0, 100.0, 0.0, 10.0), kTc);
  // Saturated high by the integral while e < 0: integrating unwinds it.
  ControllerState st{0.5};
  ControlOutput out = c.step(input(-0.002, 0.0), st);  // -2 + 50 = 48 > 10
  EXPECT_EQ(out.u, 10.0);
  EXPECT_NEAR(st.z, 0.5 + kTc * -0.002, 1e-16);
  // Saturated low while e > 0.
  st.z = -0.5;
  out = c.step(input(0.002, 0.0), st);
  EXPECT_EQ(out.u, -10.0);
  EXPECT_NEAR(st.z, -0.5 + kTc * 0.002, 1e-16);
  // Exactly at the limit is not saturation (the test is |u_unsat| > u_max): integrates.
  const Controller p_only(pid(1000.0, 0.0, 0.0, 10.0), kTc);
  st.z = 0.0;
  out = p_only.step(input(0.01, 0.0), st);
  EXPECT_EQ(out.u, 10.0);
  EXPECT_NEAR(st.z, kTc * 0.01, 1e-18);
}

TEST(Controller, NonFiniteCommandHoldsValveClosed) {
  const Controller c(pid(1.0, 0.0, 0.0), kTc);
  ControllerState st;
  const ControlOutput out = c.step(input(std::numeric_limits<double>::quiet_NaN(), 0.0), st);
  EXPECT_EQ(out.u, 0.0);
  EXPECT_TRUE(std::isnan(out.u_unsat));
}

TEST(Controller, SmcLawMatchesHandComputation) {
  ControllerParams p;
  p.type = ControllerType::smc_pid;
  p.gains = PidGains{1000.0, 5e4, 4.0};
  p.smc = ehatune::SmcParams{10.0, 10.0, 15.0};
  p.nominal = ehatune::NominalModel{80.0, 5.4645e4, 2666.0};
  p.u_max = 1000.0;  // keep it unsaturated to see the raw law
  const Controller c(p, kTc);

  ControllerInput in;
  in.e = 0.002;
  in.e1 = -0.05;
  in.e2 = 3.0;
  in.r3 = 0.1;
  in.v_p = 0.04;
  in.a_p = -2.5;
  ControllerState st{1e-4};

  // s  = kp e + ki z + kd e'   = 2 + 5 - 0.2   = 6.8
  // s' = kp e' + ki e + kd e'' = -50 + 100 + 12 = 62
  // u_eq = (kp e'' + ki e' + kd (r''' + a a_p + b v_p)) / (kd c)
  //      = (3000 - 2500 + 4 (0.1 - 200 + 2185.8)) / (4 * 2666)
  // u_sw = lambda s + k_s tanh(s'/phi) = 68 + 10 tanh(62/15)
  const double u_eq = (3000.0 - 2500.0 + 4.0 * (0.1 - 200.0 + 5.4645e4 * 0.04)) / (4.0 * 2666.0);
  const double u_sw = 68.0 + 10.0 * std::tanh(62.0 / 15.0);
  const ControlOutput out = c.step(in, st);
  EXPECT_NEAR(out.u_unsat, u_eq + u_sw, 1e-12 * std::abs(u_eq + u_sw));
  EXPECT_EQ(out.u, out.u_unsat);
  EXPECT_NEAR(st.z, 1e-4 + kTc * 0.002, 1e-18);

  // The same sample with the rig's 10 V limit saturates; e > 0 and u > 0: z frozen.
  p.u_max = 10.0;
  const Controller limited(p, kTc);
  st.z = 1e-4;
  const ControlOutput sat = limited.step(in, st);
  EXPECT_EQ(sat.u, 10.0);
  EXPECT_EQ(st.z, 1e-4);
}

TEST(Controller, SmcUsesNominalModelTerms) {
  // With e = e' = e'' = z = 0 and r''' = 0: s = s' = 0, u = kd (a a_p + b v_p) / (kd c).
  ControllerParams p;
  p.type = ControllerType::smc_pid;
  p.gains = PidGains{1.0, 1.0, 2.0};
  p.nominal = ehatune::derive_nominal(ehatune::RigParams{});
  p.u_max = 1e6;
  const Controller c(p, kTc);
  ControllerInput in;
  in.v_p = 0.01;
  in.a_p = 0.3;
  ControllerState st;
  const double expected = (p.nominal.a * 0.3 + p.nominal.b * 0.01) / p.nominal.c;
  EXPECT_NEAR(c.step(in, st).u, expected, 1e-12 * std::abs(expected));
}

TEST(GainForms, StandardParallelRoundTrip) {
  // ki = kp/ti, kd = kp td; the paper's ZN row 1020, 0.0150 s, 0.0038 s is 1020, 6.8e4, 3.876.
  const PidGains g = ehatune::to_parallel(StandardGains{1020.0, 0.015, 0.0038});
  EXPECT_DOUBLE_EQ(g.kp, 1020.0);
  EXPECT_NEAR(g.ki, 6.8e4, 1e-9);
  EXPECT_NEAR(g.kd, 3.876, 1e-12);
  const StandardGains s = ehatune::to_standard(g);
  EXPECT_DOUBLE_EQ(s.kp, 1020.0);
  EXPECT_NEAR(s.ti, 0.015, 1e-15);
  EXPECT_NEAR(s.td, 0.0038, 1e-15);

  const PidGains back = ehatune::to_parallel(ehatune::to_standard(PidGains{3.5, 0.7, 1.25}));
  EXPECT_DOUBLE_EQ(back.kp, 3.5);
  EXPECT_NEAR(back.ki, 0.7, 1e-15);
  EXPECT_NEAR(back.kd, 1.25, 1e-15);
}

TEST(GainForms, InfiniteIntegralTime) {
  const double inf = std::numeric_limits<double>::infinity();
  const PidGains g = ehatune::to_parallel(StandardGains{10.0, inf, 0.1});
  EXPECT_EQ(g.ki, 0.0);
  EXPECT_NEAR(g.kd, 1.0, 1e-15);
  const StandardGains s = ehatune::to_standard(g);
  EXPECT_TRUE(std::isinf(s.ti));
  EXPECT_GT(s.ti, 0.0);
  EXPECT_EQ(ehatune::to_parallel(s).ki, 0.0);
  EXPECT_THROW((void)ehatune::to_standard(PidGains{0.0, 1.0, 1.0}), std::invalid_argument);
}

/// The std::invalid_argument message of constructing a controller, or "" when it does not throw.
std::string construction_error(const ControllerParams& p, double tc = kTc) {
  try {
    const Controller c(p, tc);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

TEST(Controller, ConstructorRejectsUnusableParameters) {
  ControllerParams smc;
  smc.type = ControllerType::smc_pid;
  smc.gains = PidGains{1000.0, 100.0, 0.0};
  smc.nominal = ehatune::derive_nominal(ehatune::RigParams{});
  const std::string msg = construction_error(smc);
  EXPECT_NE(msg.find("kd"), std::string::npos) << msg;

  ControllerParams p = pid(1.0, 0.0, 0.0);  // PID with kd = 0 is fine
  EXPECT_EQ(construction_error(p), "");
  p.u_max = 0.0;
  EXPECT_NE(construction_error(p).find("u_max"), std::string::npos);
  p = pid(std::numeric_limits<double>::infinity(), 0.0, 0.0);
  EXPECT_NE(construction_error(p).find("kp"), std::string::npos);
  EXPECT_NE(construction_error(pid(1.0, 0.0, 0.0), 0.0).find("control_period"), std::string::npos);

  smc.gains.kd = 1.0;
  EXPECT_EQ(construction_error(smc), "");
  smc.smc.phi = 0.0;
  EXPECT_NE(construction_error(smc).find("phi"), std::string::npos);
  smc.smc.phi = 15.0;
  smc.nominal.c = 0.0;
  EXPECT_NE(construction_error(smc).find("nominal.c"), std::string::npos);
}

TEST(Controller, TypeNames) {
  EXPECT_EQ(ehatune::to_string(ControllerType::pid), "pid");
  EXPECT_EQ(ehatune::to_string(ControllerType::smc_pid), "smc_pid");
}

}  // namespace
