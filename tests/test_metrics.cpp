// MetricsAccumulator on hand-built sample sequences (MODEL.md "References and metrics"), and how
// the objective reads the metrics.

#include <gtest/gtest.h>

#include <cmath>
#include <cstddef>
#include <optional>
#include <vector>

#include "ehatune/core/metrics.hpp"
#include "ehatune/core/objective.hpp"

namespace {

using ehatune::Metrics;
using ehatune::MetricsAccumulator;
using ehatune::StepShape;

/// Feeds y_k, e_k, u_k at t_k = k T_c and returns the metrics.
Metrics accumulate(double tc, const std::vector<double>& y, const std::vector<double>& e,
                   const std::vector<double>& u, std::optional<StepShape> step) {
  MetricsAccumulator acc(tc, y.size(), step);
  for (std::size_t k = 0; k < y.size(); ++k) acc.add(static_cast<double>(k) * tc, y[k], e[k], u[k]);
  return acc.finish();
}

/// y_k of a unit step and e_k = 1 - y_k, u_k = 0.
Metrics unit_step(double tc, const std::vector<double>& y) {
  std::vector<double> e;
  for (double v : y) e.push_back(1.0 - v);
  return accumulate(tc, y, e, std::vector<double>(y.size(), 0.0), StepShape{0.0, 1.0, 0.0});
}

TEST(Metrics, IntegralMetricsOfAHandBuiltSequence) {
  // T_c = 0.1, t_k = 0, 0.1, .., 0.4; e = 1, -2, 0.5, 0, 3; u = 0, 1, -1, 2, 2.
  const Metrics m = accumulate(0.1, {0, 0, 0, 0, 0}, {1.0, -2.0, 0.5, 0.0, 3.0},
                               {0.0, 1.0, -1.0, 2.0, 2.0}, std::nullopt);
  EXPECT_EQ(m.samples, 5U);
  EXPECT_NEAR(m.rmse, std::sqrt(14.25 / 5.0), 1e-15);  // sqrt(mean e^2)
  EXPECT_NEAR(m.iae, 6.5 * 0.1, 1e-15);                // sum |e| T_c
  EXPECT_NEAR(m.ise, 14.25 * 0.1, 1e-15);              // sum e^2 T_c
  // sum t |e| T_c = (0*1 + 0.1*2 + 0.2*0.5 + 0.3*0 + 0.4*3) * 0.1
  EXPECT_NEAR(m.itae, 1.5 * 0.1, 1e-15);
  EXPECT_EQ(m.max_abs_error, 3.0);
  EXPECT_NEAR(m.control_effort, 10.0 * 0.1, 1e-15);  // sum u^2 T_c
  EXPECT_NEAR(m.chattering, 6.0, 1e-15);             // |1-0| + |-1-1| + |2+1| + |2-2|
  EXPECT_FALSE(m.has_step_metrics());
  EXPECT_FALSE(m.rise_time.has_value());
  EXPECT_FALSE(m.settling_time.has_value());
  EXPECT_FALSE(m.steady_state_error.has_value());
}

TEST(Metrics, EmptyRunIsAllZero) {
  const Metrics m = MetricsAccumulator(1e-3, 10, std::nullopt).finish();
  EXPECT_EQ(m.samples, 0U);
  EXPECT_EQ(m.rmse, 0.0);
  EXPECT_EQ(m.iae, 0.0);
  EXPECT_EQ(m.chattering, 0.0);
}

TEST(Metrics, StepMetricsOfAHandBuiltResponse) {
  // 20 samples at T_c = 0.1 of a unit step.
  std::vector<double> y = {0.0, 0.2, 0.4, 0.6, 0.8, 1.0, 1.1, 1.05, 1.0};
  while (y.size() < 18) y.push_back(1.0);
  y.push_back(0.99);
  y.push_back(0.995);
  const Metrics m = unit_step(0.1, y);
  ASSERT_TRUE(m.has_step_metrics());
  EXPECT_NEAR(*m.overshoot_pct, 10.0, 1e-12);  // 100 (1.1 - 1) / 1
  // 10 % between (0, 0) and (0.1, 0.2): 0.05. 90 % between (0.4, 0.8) and (0.5, 1.0): 0.45.
  ASSERT_TRUE(m.rise_time.has_value());
  EXPECT_NEAR(*m.rise_time, 0.4, 1e-12);
  // In the 2 % band at 0.5, out at 0.6 (1.1) and 0.7 (1.05), in again for good from 0.8.
  ASSERT_TRUE(m.settling_time.has_value());
  EXPECT_NEAR(*m.settling_time, 0.8, 1e-12);
  // Last 10 % of the 20 samples: k = 18, 19 with e = 0.01, 0.005.
  ASSERT_TRUE(m.steady_state_error.has_value());
  EXPECT_NEAR(*m.steady_state_error, 0.0075, 1e-15);
}

TEST(Metrics, StepMetricsAreNormalisedAndTimedFromT0) {
  // Step from 0.5 to 1.5 at t0 = 0.3 (T_c = 0.1, 10 samples); samples before t0 are ignored.
  const std::vector<double> y = {0.5, 0.5, 0.5, 0.5, 0.9, 1.3, 1.6, 1.5, 1.5, 1.5};
  std::vector<double> e;
  for (std::size_t k = 0; k < y.size(); ++k) e.push_back((k >= 3 ? 1.5 : 0.0) - y[k]);
  const Metrics m =
      accumulate(0.1, y, e, std::vector<double>(y.size(), 0.0), StepShape{0.5, 1.5, 0.3});
  ASSERT_TRUE(m.has_step_metrics());
  // Normalised yn = (y - 0.5)/1: 0, 0.4, 0.8, 1.1, 1, 1, 1 at ts = 0, 0.1, ...
  EXPECT_NEAR(*m.overshoot_pct, 10.0, 1e-12);
  // t10 = 0.1 * 0.1/0.4 = 0.025; t90 = 0.2 + 0.1 * 0.1/0.3 = 0.2333..
  ASSERT_TRUE(m.rise_time.has_value());
  EXPECT_NEAR(*m.rise_time, 0.2 + 0.1 / 3.0 - 0.025, 1e-12);
  ASSERT_TRUE(m.settling_time.has_value());
  EXPECT_NEAR(*m.settling_time, 0.4, 1e-12);  // from t0
  ASSERT_TRUE(m.steady_state_error.has_value());
  EXPECT_NEAR(*m.steady_state_error, 0.0, 1e-15);  // last sample only
}

TEST(Metrics, MissingRiseAndSettlingWhenNeverReached) {
  // Rises to half the step and stays: 10 % is crossed, 90 % and the 2 % band never.
  std::vector<double> y = {0.0, 0.25, 0.5};
  while (y.size() < 10) y.push_back(0.5);
  const Metrics m = unit_step(0.1, y);
  ASSERT_TRUE(m.has_step_metrics());
  EXPECT_EQ(*m.overshoot_pct, 0.0);
  EXPECT_FALSE(m.rise_time.has_value());
  EXPECT_FALSE(m.settling_time.has_value());
  ASSERT_TRUE(m.steady_state_error.has_value());
  EXPECT_NEAR(*m.steady_state_error, 0.5, 1e-15);

  // Never moving at all: no 10 % either.
  const Metrics still = unit_step(0.1, std::vector<double>(10, 0.0));
  EXPECT_FALSE(still.rise_time.has_value());
  EXPECT_FALSE(still.settling_time.has_value());
}

TEST(Metrics, LeavingTheBandAtTheEndMeansNotSettled) {
  std::vector<double> y(9, 1.0);
  y.push_back(1.05);
  const Metrics m = unit_step(0.1, y);
  EXPECT_FALSE(m.settling_time.has_value());
  EXPECT_NEAR(*m.overshoot_pct, 5.0, 1e-12);
}

TEST(Metrics, NoStepMetricsForAZeroStep) {
  const Metrics m = accumulate(0.1, {0.0, 0.0}, {0.0, 0.0}, {0.0, 0.0}, StepShape{0.0, 0.0, 0.0});
  EXPECT_FALSE(m.has_step_metrics());
}

TEST(Objective, MetricValuesAndMissingTimes) {
  // A missing rise or settling time costs the whole duration.
  const Metrics m = unit_step(0.1, std::vector<double>(10, 0.5));
  EXPECT_EQ(ehatune::metric_value(ehatune::Metric::rise_time, m, 1.0), 1.0);
  EXPECT_EQ(ehatune::metric_value(ehatune::Metric::settling_time, m, 1.0), 1.0);
  EXPECT_NEAR(ehatune::metric_value(ehatune::Metric::steady_state_error, m, 1.0), 0.5, 1e-15);
  EXPECT_EQ(ehatune::metric_value(ehatune::Metric::rmse, m, 1.0), m.rmse);
  for (ehatune::Metric metric : ehatune::all_metrics()) {
    EXPECT_EQ(ehatune::metric_from_string(ehatune::to_string(metric)), metric);
  }
  EXPECT_FALSE(ehatune::metric_from_string("nope").has_value());
}

}  // namespace
