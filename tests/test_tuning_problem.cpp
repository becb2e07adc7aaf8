// ParameterMapping and ControllerTuningProblem (MODEL.md "The paper scenario"): the mapping between
// gains and optimiser coordinates, the paper's gains on the reference rig, and a small
// deterministic PSO tuning.

#include <gtest/gtest.h>

#include <cmath>
#include <cstddef>
#include <cstdio>
#include <cstring>
#include <stdexcept>
#include <string>
#include <vector>

#include "ehatune/core/batch_evaluator.hpp"
#include "ehatune/core/controller.hpp"
#include "ehatune/core/eha_plant.hpp"
#include "ehatune/core/objective.hpp"
#include "ehatune/core/pso.hpp"
#include "ehatune/core/rig_params.hpp"
#include "ehatune/core/simulator.hpp"
#include "ehatune/core/tuning_problem.hpp"

#include "bitwise_equality.hpp"

namespace {

using ehatune::test::expect_same_history;
using ehatune::test::same_bits;

using ehatune::ControllerParams;
using ehatune::ControllerTuningProblem;
using ehatune::ControllerType;
using ehatune::EhaPlant;
using ehatune::ParameterMapping;
using ehatune::RigParams;
using ehatune::SimStatus;
using ehatune::TunedDimension;
using ehatune::TunedParameter;

TEST(ParameterMapping, ApplyAndCoordinatesWithLogScale) {
  const ParameterMapping m({TunedDimension{TunedParameter::kp, 1.0, 1e4, true},
                            TunedDimension{TunedParameter::ki, 0.0, 1e5, false},
                            TunedDimension{TunedParameter::phi, 0.1, 100.0, true}});
  EXPECT_EQ(m.size(), 3U);
  const ehatune::SearchBox box = m.box();
  ASSERT_EQ(box.dimension(), 3U);
  EXPECT_DOUBLE_EQ(box.lower[0], 0.0);  // log10(1)
  EXPECT_DOUBLE_EQ(box.upper[0], 4.0);  // log10(1e4)
  EXPECT_EQ(box.lower[1], 0.0);
  EXPECT_EQ(box.upper[1], 1e5);
  EXPECT_DOUBLE_EQ(box.lower[2], -1.0);
  EXPECT_DOUBLE_EQ(box.upper[2], 2.0);

  ControllerParams base;
  base.gains = ehatune::PidGains{7.0, 8.0, 9.0};
  base.smc.lambda = 3.0;
  const std::vector<double> x{2.5, 1234.5, 1.0};
  const ControllerParams p = m.apply(base, x);
  EXPECT_NEAR(p.gains.kp, std::pow(10.0, 2.5), 1e-12);  // 316.2
  EXPECT_EQ(p.gains.ki, 1234.5);
  EXPECT_EQ(p.gains.kd, 9.0);    // untouched
  EXPECT_EQ(p.smc.lambda, 3.0);  // untouched
  EXPECT_NEAR(p.smc.phi, 10.0, 1e-13);
  const std::vector<double> back = m.coordinates(p);
  ASSERT_EQ(back.size(), 3U);
  EXPECT_NEAR(back[0], 2.5, 1e-15);
  EXPECT_EQ(back[1], 1234.5);
  EXPECT_NEAR(back[2], 1.0, 1e-15);
  EXPECT_THROW((void)m.apply(base, std::vector<double>{1.0}), std::invalid_argument);
}

TEST(ParameterMapping, RejectsBadDimensions) {
  const auto message = [](std::vector<TunedDimension> dims) -> std::string {
    try {
      const ParameterMapping m(std::move(dims));
    } catch (const std::invalid_argument& e) {
      return e.what();
    }
    return "";
  };
  EXPECT_NE(message({}).find("tuned dimensions"), std::string::npos);
  EXPECT_NE(message({TunedDimension{TunedParameter::kd, 0.0, 20.0, true}}).find("kd.lower"),
            std::string::npos);
  EXPECT_NE(message({TunedDimension{TunedParameter::kp, 5.0, 1.0, false}}).find("kp.upper"),
            std::string::npos);
  EXPECT_NE(message({TunedDimension{TunedParameter::kp, 1.0, 2.0, false},
                     TunedDimension{TunedParameter::kp, 1.0, 2.0, false}})
                .find("repeated"),
            std::string::npos);
  EXPECT_EQ(message(ehatune::default_pid_dimensions()), "");
  for (TunedParameter t : {TunedParameter::kp, TunedParameter::ki, TunedParameter::kd,
                           TunedParameter::lambda, TunedParameter::k_s, TunedParameter::phi}) {
    EXPECT_EQ(ehatune::tuned_parameter_from_string(ehatune::to_string(t)), t);
  }
}

TEST(ParameterMapping, DefaultBoxIsModelMd) {
  const ehatune::SearchBox box = ParameterMapping(ehatune::default_pid_dimensions()).box();
  EXPECT_EQ(box.lower, (std::vector<double>{1.0, 0.0, 0.01}));
  EXPECT_EQ(box.upper, (std::vector<double>{3000.0, 1e5, 20.0}));
}

/// The paper scenario: 0.01 m step at t = 0, 0.5 s, T_c 1e-3, h 1e-5, cost RMSE, tuning kp, ki, kd.
ControllerTuningProblem<EhaPlant> paper_problem(ControllerType type,
                                                ehatune::SimConfig sim = ehatune::SimConfig{}) {
  const RigParams rig;
  ControllerParams base;
  base.type = type;
  base.nominal = ehatune::derive_nominal(rig);
  base.u_max = rig.u_max;
  return ControllerTuningProblem<EhaPlant>(EhaPlant(rig), base, ehatune::StepReference{0.01, 0.0},
                                           sim, ehatune::Objective{},
                                           ParameterMapping(ehatune::default_pid_dimensions()));
}

TEST(TuningProblem, PaperGainsOnTheReferenceRig) {
  const auto smc = paper_problem(ControllerType::smc_pid);
  const auto pid = paper_problem(ControllerType::pid);
  ASSERT_EQ(smc.dimension(), 3U);
  const std::vector<double> pso_gains{1118.2151, 7.3e-6, 4.0390734};  // paper, PSO-tuned
  const std::vector<double> zn_gains{1020.0, 6.8e4, 3.876};           // paper, Table I
  const ehatune::Evaluation smc_pso = smc.evaluate(pso_gains);
  const ehatune::Evaluation smc_zn = smc.evaluate(zn_gains);
  const ehatune::Evaluation pid_zn = pid.evaluate(zn_gains);
  std::printf("measured: RMSE PID/ZN %.8g, SMC/ZN %.8g, SMC/PSO %.8g\n", pid_zn.cost, smc_zn.cost,
              smc_pso.cost);
  for (const ehatune::Evaluation& e : {smc_pso, smc_zn, pid_zn}) {
    EXPECT_EQ(e.status, SimStatus::ok);
    EXPECT_TRUE(std::isfinite(e.cost));
    EXPECT_GT(e.cost, 0.0);
    EXPECT_LT(e.cost, 0.01);  // below the RMSE of never moving (the step itself)
  }
  // Table II's ordering (MODEL.md: the ordering carries over to the reference rig):
  // PID/ZN > SMC/ZN > SMC/PSO. The gaps (16 %, 0.17 %) are far above the ~1e-5 integration error.
  EXPECT_LT(smc_zn.cost, pid_zn.cost);
  EXPECT_LT(smc_pso.cost, smc_zn.cost);

  // The cost is the run's RMSE.
  const ehatune::SimResult run = smc.simulate_candidate(zn_gains);
  EXPECT_EQ(run.status, SimStatus::ok);
  EXPECT_EQ(run.metrics.rmse, smc_zn.cost);
  EXPECT_EQ(run.metrics.samples, 500U);
  // And it says what it took: T/h = 0.5 s / 1e-5 s RK4 steps.
  EXPECT_EQ(run.plant_steps, 50000U);
  EXPECT_EQ(smc_zn.plant_steps, 50000U);
}

TEST(TuningProblem, UnusableCandidateIsAFailureNotAnException) {
  // kd = 0 makes the SMC's u_eq divide by zero: a diverged candidate with the penalty cost.
  const auto smc = paper_problem(ControllerType::smc_pid);
  ehatune::Evaluation e;
  ASSERT_NO_THROW(e = smc.evaluate(std::vector<double>{1000.0, 0.0, 0.0}));
  EXPECT_EQ(e.status, SimStatus::diverged);
  EXPECT_GE(e.cost, ehatune::kFailurePenalty);
  EXPECT_TRUE(std::isfinite(e.cost));
  EXPECT_EQ(e.plant_steps, 0U);  // refused before simulating
}

// ---- a small PSO tuning on the rig: bit-identical history
// ------------------------------------------

TEST(TuningProblem, SmallPsoTuningIsDeterministic) {
  const auto problem = paper_problem(ControllerType::smc_pid, ehatune::SimConfig{0.1, 1e-3, 1e-5});
  ehatune::PsoSettings s;
  s.particles = 6;
  s.iterations = 4;
  s.seed = 2024;
  // ZN gains as the first particle, as a job would seed it.
  const std::vector<double> zn{1020.0, 6.8e4, 3.876};
  const ehatune::ParticleSwarm pso(s, problem.mapping().box(), {zn});

  const ehatune::PsoResult one = pso.run(problem, ehatune::BatchEvaluator(1));
  const ehatune::PsoResult two = pso.run(problem, ehatune::BatchEvaluator(2));
  const ehatune::PsoResult eight = pso.run(problem, ehatune::BatchEvaluator(8));
  ASSERT_EQ(one.history.size(), 4U);
  // Each iteration's RK4 steps: 6 candidates x T/h = 1e4, fewer only for those that failed.
  for (const ehatune::IterationReport& r : one.history) {
    EXPECT_LE(r.plant_steps, 6U * 10000U);
    if (r.failed == 0) {
      EXPECT_EQ(r.plant_steps, 6U * 10000U);
    }
  }
  expect_same_history(one.history, two.history);
  expect_same_history(one.history, eight.history);
  // gbest is at least as good as the seeded ZN particle.
  EXPECT_LE(one.state.gbest_cost, problem.evaluate(zn).cost);
  EXPECT_EQ(one.state.gbest_status, SimStatus::ok);

  // Export after iteration 2 and restore.
  const ehatune::BatchEvaluator evaluator(2);
  ehatune::SwarmState state = pso.initial_state();
  std::vector<ehatune::IterationReport> joined;
  for (int i = 0; i < 2; ++i) {
    const auto report = pso.iterate(problem, evaluator, state);
    ASSERT_TRUE(report.has_value());
    joined.push_back(*report);
  }
  ehatune::PsoRunControl control;
  control.resume = state;
  const ehatune::PsoResult rest = pso.run(problem, ehatune::BatchEvaluator(8), control);
  joined.insert(joined.end(), rest.history.begin(), rest.history.end());
  expect_same_history(one.history, joined);
  EXPECT_TRUE(same_bits(rest.state.gbest_cost, one.state.gbest_cost));
  std::printf("measured: 6x4 PSO on the rig (0.1 s): gbest RMSE %.8g at kp %.6g ki %.6g kd %.6g\n",
              one.state.gbest_cost, one.state.gbest_position[0], one.state.gbest_position[1],
              one.state.gbest_position[2]);
}

}  // namespace
