// ParticleSwarm with BatchEvaluator (MODEL.md "PSO", paper eqs. 19-21): convergence on test
// functions, bit-for-bit determinism across thread counts and export/restore, initial particles,
// stall rule, cancellation, validation.

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <limits>
#include <numbers>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "ehatune/core/batch_evaluator.hpp"
#include "ehatune/core/cancel_token.hpp"
#include "ehatune/core/problem.hpp"
#include "ehatune/core/pso.hpp"
#include "ehatune/core/rng.hpp"

#include "bitwise_equality.hpp"

namespace {

using ehatune::test::expect_same_history;
using ehatune::test::expect_same_report;
using ehatune::test::expect_same_state;
using ehatune::test::same_bits;

using ehatune::BatchEvaluator;
using ehatune::Evaluation;
using ehatune::IterationReport;
using ehatune::ParticleSwarm;
using ehatune::PsoResult;
using ehatune::PsoRunControl;
using ehatune::PsoSettings;
using ehatune::SearchBox;
using ehatune::SimStatus;
using ehatune::StopReason;
using ehatune::SwarmState;

/// f(x) = sum x_i^2, minimum 0 at the origin.
class Sphere final : public ehatune::Problem {
 public:
  explicit Sphere(std::size_t dim) : dim_(dim) {}
  [[nodiscard]] std::size_t dimension() const override { return dim_; }
  [[nodiscard]] Evaluation evaluate(std::span<const double> x) const override {
    double f = 0.0;
    for (double v : x) f += v * v;
    return Evaluation{f, SimStatus::ok};
  }

 private:
  std::size_t dim_;
};

/// f(x) = 10 d + sum (x_i^2 - 10 cos(2 pi x_i)), global minimum 0 at the origin, local minima
/// near every integer point.
class Rastrigin final : public ehatune::Problem {
 public:
  explicit Rastrigin(std::size_t dim) : dim_(dim) {}
  [[nodiscard]] std::size_t dimension() const override { return dim_; }
  [[nodiscard]] Evaluation evaluate(std::span<const double> x) const override {
    double f = 10.0 * static_cast<double>(x.size());
    for (double v : x) f += v * v - 10.0 * std::cos(2.0 * std::numbers::pi * v);
    return Evaluation{f, SimStatus::ok};
  }

 private:
  std::size_t dim_;
};

/// Constant cost: nothing ever improves after the first iteration.
class Flat final : public ehatune::Problem {
 public:
  [[nodiscard]] std::size_t dimension() const override { return 2; }
  [[nodiscard]] Evaluation evaluate(std::span<const double>) const override {
    return Evaluation{1.0, SimStatus::ok};
  }
};

/// Sphere whose `limit`-th evaluation raises a cancel token (to cancel inside a batch).
class CancellingSphere final : public ehatune::Problem {
 public:
  CancellingSphere(std::size_t dim, ehatune::CancelToken token, std::size_t limit)
      : sphere_(dim), token_(std::move(token)), limit_(limit) {}
  [[nodiscard]] std::size_t dimension() const override { return sphere_.dimension(); }
  [[nodiscard]] Evaluation evaluate(std::span<const double> x) const override {
    if (count_.fetch_add(1) + 1 == limit_) token_.cancel();
    return sphere_.evaluate(x);
  }

 private:
  Sphere sphere_;
  ehatune::CancelToken token_;
  std::size_t limit_;
  mutable std::atomic<std::size_t> count_{0};
};

SearchBox cube(std::size_t dim, double half) {
  return SearchBox{std::vector<double>(dim, -half), std::vector<double>(dim, half)};
}

PsoSettings settings(std::size_t particles, std::size_t iterations, std::uint64_t seed) {
  PsoSettings s;
  s.particles = particles;
  s.iterations = iterations;
  s.seed = seed;
  return s;
}

// ---- convergence ------------------------------------------------------------------------------

TEST(Pso, SphereTenDimensions) {
  // 30 particles x 1000 iterations reach 1e-8 for every seed tried (worst of 30 seeds: 4e-25).
  const Sphere sphere(10);
  const BatchEvaluator evaluator(2);
  for (std::uint64_t seed : {1U, 2U, 3U, 4U, 5U}) {
    const ParticleSwarm pso(settings(30, 1000, seed), cube(10, 5.0));
    const PsoResult r = pso.run(sphere, evaluator);
    EXPECT_EQ(r.stop, StopReason::iterations);
    EXPECT_EQ(r.history.size(), 1000U);
    EXPECT_LT(r.state.gbest_cost, 1e-8) << "seed " << seed;
    EXPECT_EQ(r.state.evaluations, 30000U);
    std::printf("measured: sphere-10 seed %u gbest %.3g\n", static_cast<unsigned>(seed),
                r.state.gbest_cost);
  }
}

TEST(Pso, RastriginTwoDimensionsFindsTheGlobalOptimum) {
  // f < 1e-6 needs |x_i| < ~7e-5 around the origin, past the local minima at the integer points.
  // 30 x 200 succeeded for 100 of 100 seeds tried; the test asks 9 of 10.
  const Rastrigin rastrigin(2);
  const BatchEvaluator evaluator(2);
  int successes = 0;
  for (std::uint64_t seed = 1; seed <= 10; ++seed) {
    const ParticleSwarm pso(settings(30, 200, seed), cube(2, 5.12));
    const PsoResult r = pso.run(rastrigin, evaluator);
    if (r.state.gbest_cost < 1e-6) ++successes;
    // gbest never gets worse
    for (std::size_t i = 1; i < r.history.size(); ++i) {
      EXPECT_LE(r.history[i].gbest_cost, r.history[i - 1].gbest_cost);
    }
  }
  std::printf("measured: Rastrigin-2 reached f < 1e-6 for %d of 10 seeds\n", successes);
  EXPECT_GE(successes, 9);
}

// ---- the update equations ---------------------------------------------------------------------

TEST(Pso, MoveFollowsTheVelocityEquation) {
  // v = w v + c1 r1 (pbest - x) + c2 r2 (gbest - x), clamped to 20 % of the range; x = clamp(x +
  // v); w(k) = w_max - (w_max - w_min) k / k_max, r1 then r2 per dimension from the particle's
  // stream.
  const PsoSettings s = settings(8, 10, 7);
  const SearchBox box{{-1.0, 0.0, 10.0}, {1.0, 4.0, 20.0}};
  const ParticleSwarm pso(s, box);
  const Sphere sphere(3);
  const BatchEvaluator evaluator(1);
  SwarmState before = pso.initial_state();
  for (int i = 0; i < 3; ++i) ASSERT_TRUE(pso.iterate(sphere, evaluator, before).has_value());
  SwarmState after = before;
  ASSERT_TRUE(pso.iterate(sphere, evaluator, after).has_value());

  // 10 iterations: moves k = 0 .. 8, k_max = 8 (first move w_max, last w_min).
  const double k = 3.0;  // the move after the 4th evaluation
  const double w = s.w_max - (s.w_max - s.w_min) * k / 8.0;
  for (std::size_t p = 0; p < s.particles; ++p) {
    ehatune::Rng rng(before.rng[p]);
    for (std::size_t d = 0; d < 3; ++d) {
      const std::size_t i = p * 3 + d;
      const double r1 = rng.uniform();
      const double r2 = rng.uniform();
      const double vmax = 0.2 * (box.upper[d] - box.lower[d]);
      const double x = before.positions[i];
      double v = w * before.velocities[i] + s.c1 * r1 * (after.pbest_positions[i] - x) +
                 s.c2 * r2 * (after.gbest_position[d] - x);
      v = std::clamp(v, -vmax, vmax);
      EXPECT_DOUBLE_EQ(after.velocities[i], v) << "p " << p << " d " << d;
      EXPECT_DOUBLE_EQ(after.positions[i], std::clamp(x + v, box.lower[d], box.upper[d]));
    }
    EXPECT_EQ(after.rng[p], rng.state());
  }
  for (std::size_t i = 0; i < after.positions.size(); ++i) {
    EXPECT_GE(after.positions[i], box.lower[i % 3]);
    EXPECT_LE(after.positions[i], box.upper[i % 3]);
  }
}

// ---- determinism ------------------------------------------------------------------------------

TEST(Pso, HistoryIsBitIdenticalForAnyThreadCountAndRun) {
  const Rastrigin rastrigin(3);
  const ParticleSwarm pso(settings(25, 60, 11), cube(3, 5.12));
  const PsoResult one = pso.run(rastrigin, BatchEvaluator(1));
  const PsoResult two = pso.run(rastrigin, BatchEvaluator(2));
  const PsoResult eight = pso.run(rastrigin, BatchEvaluator(8));
  const PsoResult again = pso.run(rastrigin, BatchEvaluator(8));
  ASSERT_EQ(one.history.size(), 60U);
  expect_same_history(one.history, two.history);
  expect_same_history(one.history, eight.history);
  expect_same_history(eight.history, again.history);
  expect_same_state(one.state, eight.state);
  EXPECT_EQ(BatchEvaluator(8).threads(), 8U);
}

TEST(Pso, ExportAndRestoreContinuesBitIdentically) {
  const Rastrigin rastrigin(3);
  const ParticleSwarm pso(settings(20, 30, 5), cube(3, 5.12));
  const BatchEvaluator evaluator(2);
  const PsoResult whole = pso.run(rastrigin, evaluator);

  constexpr std::size_t kSplit = 12;
  SwarmState state = pso.initial_state();
  std::vector<IterationReport> first;
  for (std::size_t i = 0; i < kSplit; ++i) {
    const auto report = pso.iterate(rastrigin, evaluator, state);
    ASSERT_TRUE(report.has_value());
    first.push_back(*report);
  }
  const SwarmState exported = state;  // what a job would persist
  PsoRunControl control;
  control.resume = exported;
  const PsoResult resumed = pso.run(rastrigin, BatchEvaluator(8), control);
  EXPECT_EQ(resumed.stop, StopReason::iterations);
  ASSERT_EQ(resumed.history.size(), 30U - kSplit);

  std::vector<IterationReport> joined = first;
  joined.insert(joined.end(), resumed.history.begin(), resumed.history.end());
  expect_same_history(whole.history, joined);
  expect_same_state(whole.state, resumed.state);
}

TEST(Pso, ObserverSeesEveryIteration) {
  const Sphere sphere(2);
  const ParticleSwarm pso(settings(5, 7, 3), cube(2, 1.0));
  std::vector<std::size_t> seen;
  PsoRunControl control;
  control.observer = [&seen](const IterationReport& r, const SwarmState& s) {
    EXPECT_EQ(r.iteration, s.iteration);
    EXPECT_EQ(r.evaluations, 5 * s.iteration);
    seen.push_back(r.iteration);
  };
  const PsoResult r = pso.run(sphere, BatchEvaluator(1), control);
  EXPECT_EQ(seen, (std::vector<std::size_t>{1, 2, 3, 4, 5, 6, 7}));
  EXPECT_EQ(r.history.size(), 7U);
}

// ---- initial particles ------------------------------------------------------------------------

TEST(Pso, InitialParticlesTakeTheFirstPositions) {
  const std::vector<std::vector<double>> initial{{0.0, 0.0}, {1.5, -2.0}};
  const ParticleSwarm seeded(settings(6, 10, 9), cube(2, 5.0), initial);
  const ParticleSwarm plain(settings(6, 10, 9), cube(2, 5.0));
  const SwarmState s = seeded.initial_state();
  const SwarmState p = plain.initial_state();
  EXPECT_EQ(s.positions[0], 0.0);
  EXPECT_EQ(s.positions[1], 0.0);
  EXPECT_EQ(s.positions[2], 1.5);
  EXPECT_EQ(s.positions[3], -2.0);
  // The other particles, the velocities and the streams do not depend on the initial particles.
  EXPECT_TRUE(std::equal(s.positions.begin() + 4, s.positions.end(), p.positions.begin() + 4));
  EXPECT_TRUE(same_bits(s.velocities, p.velocities));
  EXPECT_EQ(s.rng, p.rng);
  EXPECT_EQ(s.iteration, 0U);
  EXPECT_TRUE(std::isinf(s.gbest_cost));

  // The first iteration evaluates them: the optimum given as particle 0 is gbest at once.
  SwarmState state = s;
  const auto report = seeded.iterate(Sphere(2), BatchEvaluator(1), state);
  ASSERT_TRUE(report.has_value());
  EXPECT_EQ(report->gbest_cost, 0.0);
  EXPECT_EQ(report->gbest_position, (std::vector<double>{0.0, 0.0}));
  EXPECT_EQ(state.pbest_costs[1], 1.5 * 1.5 + 2.0 * 2.0);
}

// ---- stopping ---------------------------------------------------------------------------------

TEST(Pso, StallRuleStopsEarly) {
  // Nothing improves after iteration 1, so with stall_iterations = 5 the run stops after 6.
  PsoSettings s = settings(4, 50, 1);
  s.stall_iterations = 5;
  const ParticleSwarm pso(s, cube(2, 1.0));
  const PsoResult r = pso.run(Flat(), BatchEvaluator(1));
  EXPECT_EQ(r.stop, StopReason::stalled);
  EXPECT_EQ(r.history.size(), 6U);
  EXPECT_EQ(r.state.iteration, 6U);
  EXPECT_EQ(r.state.last_improvement, 1U);

  // Off (stall_iterations = 0): the flat problem runs the whole budget.
  s.stall_iterations = 0;
  const PsoResult full = ParticleSwarm(s, cube(2, 1.0)).run(Flat(), BatchEvaluator(1));
  EXPECT_EQ(full.stop, StopReason::iterations);
  EXPECT_EQ(full.history.size(), 50U);

  // On the sphere: when it stops, gbest has not moved for exactly stall_iterations iterations.
  s.stall_iterations = 5;
  const PsoResult sphere = ParticleSwarm(s, cube(2, 1.0)).run(Sphere(2), BatchEvaluator(1));
  if (sphere.stop == StopReason::stalled) {
    const std::size_t last = sphere.state.last_improvement;
    EXPECT_EQ(sphere.state.iteration - last, 5U);
    EXPECT_EQ(sphere.history.back().gbest_cost, sphere.history[last - 1].gbest_cost);
    if (last >= 2) {
      EXPECT_LT(sphere.history[last - 1].gbest_cost, sphere.history[last - 2].gbest_cost);
    }
  } else {
    EXPECT_EQ(sphere.history.size(), 50U);
  }

  // stall_tolerance = 1: progress would need gbest < 0, so it stalls right after iteration 6.
  s.stall_tolerance = 1.0;
  const PsoResult strict = ParticleSwarm(s, cube(2, 1.0)).run(Sphere(2), BatchEvaluator(1));
  EXPECT_EQ(strict.stop, StopReason::stalled);
  EXPECT_EQ(strict.history.size(), 6U);
}

TEST(Pso, CancelledBeforeTheFirstBatch) {
  const ParticleSwarm pso(settings(5, 10, 1), cube(2, 1.0));
  PsoRunControl control;
  control.cancel.cancel();
  const PsoResult r = pso.run(Sphere(2), BatchEvaluator(2), control);
  EXPECT_EQ(r.stop, StopReason::cancelled);
  EXPECT_TRUE(r.history.empty());
  expect_same_state(r.state, pso.initial_state());
}

TEST(Pso, CancelledInsideABatchKeepsTheLastCompleteIteration) {
  const std::size_t n = 10;
  const ParticleSwarm pso(settings(n, 20, 4), cube(3, 5.0));
  const Sphere sphere(3);
  SwarmState reference = pso.initial_state();
  for (int i = 0; i < 2; ++i) ASSERT_TRUE(pso.iterate(sphere, BatchEvaluator(1), reference));

  for (std::size_t threads : {1U, 2U}) {
    PsoRunControl control;
    const CancellingSphere cancelling(3, control.cancel, 2 * n + 4);  // inside the 3rd batch
    const PsoResult r = pso.run(cancelling, BatchEvaluator(threads), control);
    EXPECT_EQ(r.stop, StopReason::cancelled) << threads << " threads";
    EXPECT_EQ(r.history.size(), 2U);
    expect_same_state(r.state, reference);
  }

  // iterate() itself leaves the state untouched and returns nullopt.
  ehatune::CancelToken token;
  const CancellingSphere cancelling(3, token, 3);
  SwarmState state = reference;
  EXPECT_FALSE(pso.iterate(cancelling, BatchEvaluator(2), state, token).has_value());
  expect_same_state(state, reference);
}

TEST(Pso, BatchEvaluatorMarksSkippedCandidatesCancelled) {
  ehatune::CancelToken token;
  token.cancel();
  const std::vector<double> xs(8, 0.5);
  std::vector<Evaluation> out(4);
  BatchEvaluator(2).evaluate(Sphere(2), xs, out, token);
  for (const Evaluation& e : out) {
    EXPECT_EQ(e.status, SimStatus::cancelled);
    EXPECT_GE(e.cost, ehatune::kFailurePenalty);
  }
  std::vector<Evaluation> wrong(3);
  EXPECT_THROW(BatchEvaluator(1).evaluate(Sphere(2), xs, wrong), std::invalid_argument);
}

// ---- validation -------------------------------------------------------------------------------

template <class F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

void expect_names(const std::string& message, const std::string& name) {
  EXPECT_EQ(message.rfind(name + " = ", 0), 0U) << "expected '" << name << "' in: " << message;
}

TEST(Pso, ValidateSettingsNamesTheField) {
  const auto check = [](PsoSettings s, const std::string& name) {
    expect_names(error_of([&] { ehatune::validate(s); }), name);
    expect_names(error_of([&] { const ParticleSwarm pso(s, cube(2, 1.0)); }), name);
  };
  EXPECT_EQ(error_of([] { ehatune::validate(PsoSettings{}); }), "");
  PsoSettings s;
  s.particles = 0;
  check(s, "particles");
  s = PsoSettings{};
  s.iterations = 0;
  check(s, "iterations");
  s = PsoSettings{};
  s.w_min = 1.0;  // above w_max = 0.9
  check(s, "w_min");
  s = PsoSettings{};
  s.c1 = -1.0;
  check(s, "c1");
  s = PsoSettings{};
  s.c2 = std::numeric_limits<double>::infinity();
  check(s, "c2");
  s = PsoSettings{};
  s.velocity_clamp = 0.0;
  check(s, "velocity_clamp");
  s = PsoSettings{};
  s.stall_tolerance = -0.1;
  check(s, "stall_tolerance");
  s = PsoSettings{};
  s.max_seconds = std::numeric_limits<double>::quiet_NaN();
  check(s, "max_seconds");
}

TEST(Pso, ValidateSearchBoxNamesTheBound) {
  expect_names(error_of([] { ehatune::validate(SearchBox{}); }), "search box dimension");
  expect_names(error_of([] {
                 ehatune::validate(SearchBox{{0.0, 0.0}, {1.0}});
               }),
               "upper bound count");
  expect_names(error_of([] {
                 ehatune::validate(SearchBox{{0.0, 2.0}, {1.0, 2.0}});
               }),
               "bound[1].upper");
  expect_names(error_of([] {
                 ehatune::validate(SearchBox{{std::numeric_limits<double>::quiet_NaN()}, {1.0}});
               }),
               "bound[0].lower");
  const PsoSettings s = settings(3, 5, 1);
  expect_names(error_of([&] {
                 const ParticleSwarm pso(s, cube(2, 1.0), {{0.0, 1.5}});
               }),
               "initial[0][1]");
  expect_names(error_of([&] { const ParticleSwarm pso(s, cube(2, 1.0), {{0.0}}); }),
               "initial[0] size");
  expect_names(
      error_of([&] {
        const ParticleSwarm pso(s, cube(2, 1.0), {{0.0, 0.0}, {0.0, 0.0}, {0.0, 0.0}, {0.0, 0.0}});
      }),
      "initial particle count");
}

TEST(Pso, RejectsIncompatibleStateAndMisuse) {
  const ParticleSwarm pso(settings(5, 3, 1), cube(2, 1.0));
  const ParticleSwarm bigger(settings(6, 3, 1), cube(2, 1.0));
  EXPECT_THROW(pso.check_compatible(bigger.initial_state()), std::invalid_argument);
  PsoRunControl control;
  control.resume = bigger.initial_state();
  EXPECT_THROW((void)pso.run(Sphere(2), BatchEvaluator(1), control), std::invalid_argument);
  // Wrong problem dimension.
  SwarmState state = pso.initial_state();
  EXPECT_THROW((void)pso.iterate(Sphere(3), BatchEvaluator(1), state), std::invalid_argument);
  // Budget spent.
  for (int i = 0; i < 3; ++i) ASSERT_TRUE(pso.iterate(Sphere(2), BatchEvaluator(1), state));
  EXPECT_THROW((void)pso.iterate(Sphere(2), BatchEvaluator(1), state), std::invalid_argument);
  // A finished state resumes to nothing.
  control.resume = state;
  const PsoResult done = pso.run(Sphere(2), BatchEvaluator(1), control);
  EXPECT_TRUE(done.history.empty());
  EXPECT_EQ(done.stop, StopReason::iterations);
}

TEST(Pso, TheTimeBudgetCountsTheSecondsARestoredSwarmRanBefore) {
  PsoSettings s = settings(5, 6, 3);
  s.max_seconds = 1e6;  // never reached by this run alone
  const ParticleSwarm pso(s, cube(2, 1.0));
  const PsoResult whole = pso.run(Sphere(2), BatchEvaluator(1), PsoRunControl{});
  EXPECT_EQ(whole.stop, StopReason::iterations);
  EXPECT_EQ(whole.history.size(), 6u);

  // Restored after 3 iterations by a process that had already used the whole budget: it stops
  // before the next iteration, with the state as it was restored.
  SwarmState state = pso.initial_state();
  for (int i = 0; i < 3; ++i) ASSERT_TRUE(pso.iterate(Sphere(2), BatchEvaluator(1), state));
  PsoRunControl spent;
  spent.resume = state;
  spent.elapsed_before = 1e6;
  const PsoResult stopped = pso.run(Sphere(2), BatchEvaluator(1), spent);
  EXPECT_EQ(stopped.stop, StopReason::time_budget);
  EXPECT_TRUE(stopped.history.empty());
  EXPECT_EQ(stopped.state.iteration, 3u);
  EXPECT_GE(stopped.elapsed_seconds, 1e6);
  // With budget left it goes on, and reports the seconds of both runs.
  PsoRunControl left = spent;
  left.elapsed_before = 2.5;
  const PsoResult rest = pso.run(Sphere(2), BatchEvaluator(1), left);
  EXPECT_EQ(rest.stop, StopReason::iterations);
  EXPECT_EQ(rest.history.size(), 3u);
  EXPECT_GE(rest.elapsed_seconds, 2.5);
  // Seconds that cannot be are a programming error, named with their value.
  left.elapsed_before = -1.0;
  expect_names(error_of([&] { (void)pso.run(Sphere(2), BatchEvaluator(1), left); }),
               "elapsed_before");
  left.elapsed_before = std::numeric_limits<double>::infinity();
  EXPECT_THROW((void)pso.run(Sphere(2), BatchEvaluator(1), left), std::invalid_argument);
}

TEST(Pso, StopReasonNames) {
  EXPECT_EQ(ehatune::to_string(StopReason::iterations), "iterations");
  EXPECT_EQ(ehatune::to_string(StopReason::stalled), "stalled");
  EXPECT_EQ(ehatune::to_string(StopReason::time_budget), "time_budget");
  EXPECT_EQ(ehatune::to_string(StopReason::cancelled), "cancelled");
}

}  // namespace
