// The paper scenario end to end (MODEL.md "The paper scenario"; must-show 7 of issue 2): ZN on the
// reference rig, PSO of the SMC's PID surface (30 particles x 100 iterations, 1.5e8 RK4 steps),
// and Table II's ordering RMSE(SMC+PSO) < RMSE(SMC+ZN) < RMSE(PID+ZN). The PSO gains must also
// beat the paper's published PSO gains simulated on the same rig.

#include <gtest/gtest.h>

#include <cmath>

#include "ehatune/core/paper_experiment.hpp"

namespace ehatune {
namespace {

const PaperResult& paper() {
  static const PaperResult result = run_paper_experiment(PaperOptions{});
  return result;
}

const PaperRow& row(const std::string& name) {
  for (const PaperRow& r : paper().rows)
    if (r.name == name) return r;
  throw std::runtime_error("no row " + name);
}

TEST(PaperExperiment, ZieglerNicholsFindsTheUltimateGain) {
  ASSERT_TRUE(paper().zn.found) << paper().zn.message;
  EXPECT_NEAR(paper().zn.pid.standard.kp, 1020.0, 0.05 * 1020.0);
}

TEST(PaperExperiment, EveryRowSimulatesToTheEnd) {
  ASSERT_EQ(paper().rows.size(), 4u);
  for (const PaperRow& r : paper().rows) {
    EXPECT_EQ(r.outcome.result.status, SimStatus::ok) << r.name << ": " << r.outcome.result.message;
    EXPECT_EQ(r.outcome.result.metrics.samples, 500u) << r.name;
    EXPECT_TRUE(std::isfinite(r.outcome.result.metrics.rmse)) << r.name;
  }
}

TEST(PaperExperiment, TableTwoOrdersAsInThePaper) {
  const double pid_zn = row("PID+ZN").outcome.result.metrics.rmse;
  const double smc_zn = row("SMC+ZN").outcome.result.metrics.rmse;
  const double smc_pso = row("SMC+PSO").outcome.result.metrics.rmse;
  EXPECT_LT(smc_pso, smc_zn);
  EXPECT_LT(smc_zn, pid_zn);
}

TEST(PaperExperiment, PsoGainsBeatThePublishedPsoGainsOnThisRig) {
  const PaperRow& published = row("SMC+paper PSO gains");
  EXPECT_DOUBLE_EQ(published.outcome.controller.gains.kp, kPaperPsoGains.kp);
  EXPECT_LT(row("SMC+PSO").outcome.result.metrics.rmse, published.outcome.result.metrics.rmse);
}

TEST(PaperExperiment, SwarmRunsItsWholeBudgetAndNeverLosesItsBest) {
  const TuningOutcome& pso = paper().pso;
  ASSERT_EQ(pso.history.size(), 100u);
  EXPECT_EQ(pso.evaluations, 3000u);
  EXPECT_EQ(pso.stop, StopReason::iterations);
  for (std::size_t i = 1; i < pso.history.size(); ++i) {
    EXPECT_LE(pso.history[i].gbest_cost, pso.history[i - 1].gbest_cost) << "iteration " << i + 1;
  }
  // The final run of the gbest gains reproduces the cost the swarm recorded for them.
  EXPECT_EQ(pso.best.evaluation.cost, pso.history.back().gbest_cost);
  // The search improves on its first swarm (which held the ZN gains).
  EXPECT_LT(pso.history.back().gbest_cost, pso.history.front().gbest_cost);
}

}  // namespace
}  // namespace ehatune
