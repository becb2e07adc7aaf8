// The Nelder-Mead polish (docs/model.md "Polish"): on analytic problems through a tiny Problem
// (convergence, bounds, budget, the 1e-12 spread rule, Deb's rules), then polished paper-rig jobs
// through run_tuning (cost <= the swarm's gbest, bit-identical for 1/2/8 threads, export/resume
// mid-polish bit-identical also through the JSON checkpoint), the spec and result JSON, and one
// kill -9 of the real server during the polish.

#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>

#include "bitwise_equality.hpp"
#include "ehatune/core/job.hpp"
#include "ehatune/core/nelder_mead.hpp"
#include "ehatune/wire/job_spec_json.hpp"
#include "ehatune/wire/result_json.hpp"
#include "ehatune/wire/spec_error.hpp"
#include "ehatune/wire/swarm_state_json.hpp"
#include "serve_process.hpp"
#include "server_test_support.hpp"
#include "store_test_support.hpp"

namespace ehatune::test {
namespace {

using nlohmann::json;
using namespace std::chrono_literals;

/// A Problem from a function of x returning (cost, violation); status always ok.
class Analytic final : public Problem {
 public:
  using Function = std::function<std::pair<double, double>(std::span<const double>)>;
  Analytic(std::size_t dimension, Function f) : dimension_(dimension), f_(std::move(f)) {}
  [[nodiscard]] std::size_t dimension() const override { return dimension_; }
  [[nodiscard]] Evaluation evaluate(std::span<const double> x) const override {
    const auto [cost, violation] = f_(x);
    Evaluation e;
    e.cost = cost;
    e.violation = violation;
    return e;
  }

 private:
  std::size_t dimension_;
  Function f_;
};

/// `1 + sum (x_d - c_d)^2`: its minimum 1 at c, so the spread rule's relative 1e-12 is absolute.
Analytic quadratic(std::vector<double> c) {
  const std::size_t n = c.size();
  return Analytic(n, [c = std::move(c)](std::span<const double> x) {
    double f = 1.0;
    for (std::size_t d = 0; d < x.size(); ++d) f += (x[d] - c[d]) * (x[d] - c[d]);
    return std::pair{f, 0.0};
  });
}

/// `1 + (1 - x)^2 + 100 (y - x^2)^2`, minimum 1 at (1, 1).
Analytic rosenbrock() {
  return Analytic(2, [](std::span<const double> x) {
    const double a = 1.0 - x[0];
    const double b = x[1] - x[0] * x[0];
    return std::pair{1.0 + a * a + 100.0 * b * b, 0.0};
  });
}

SearchBox cube(std::size_t n, double lo, double hi) {
  return SearchBox{std::vector<double>(n, lo), std::vector<double>(n, hi)};
}

NelderMeadSettings budget(std::size_t evaluations) {
  NelderMeadSettings s;
  s.evaluations = evaluations;
  return s;
}

Standing standing_at(const Problem& p, std::span<const double> x) {
  const Evaluation e = p.evaluate(x);
  return Standing{e.cost, e.violation, e.status};
}

std::vector<double> best_of(const PolishState& s) {
  return {s.vertices.begin(), s.vertices.begin() + static_cast<std::ptrdiff_t>(s.dimension)};
}

void expect_same_polish(const PolishState& a, const PolishState& b) {
  EXPECT_EQ(a.pso_iteration, b.pso_iteration);
  EXPECT_EQ(a.pso_evaluations, b.pso_evaluations);
  EXPECT_EQ(a.steps, b.steps);
  EXPECT_EQ(a.evaluations, b.evaluations);
  EXPECT_EQ(a.dimension, b.dimension);
  EXPECT_TRUE(same_bits(a.vertices, b.vertices));
  EXPECT_TRUE(same_bits(a.costs, b.costs));
  EXPECT_EQ(a.status, b.status);
  EXPECT_TRUE(same_bits(a.violations, b.violations));
}

const BatchEvaluator& one_thread() {
  static const BatchEvaluator e(1);
  return e;
}

TEST(NelderMead, QuadraticConvergesByTheSpreadRule) {
  const Analytic p = quadratic({0.3, -1.2, 2.5});
  const NelderMead nm(budget(5000), cube(3, -5.0, 5.0));
  const std::vector<double> start{3.0, 2.0, -4.0};
  const PolishResult r = nm.run(p, one_thread(), start, standing_at(p, start));
  EXPECT_EQ(r.stop, PolishStop::converged);
  EXPECT_LT(r.state.evaluations, 5000u);
  // Converged: every vertex within 1e-12 of the best in cost, so f_best - 1 = |x - c|^2 is of the
  // order of the simplex's own spread; 1e-10 (distance 1e-5) bounds it with room.
  EXPECT_LT(r.state.costs[0] - 1.0, 1e-10);
  const std::vector<double> x = best_of(r.state);
  EXPECT_NEAR(x[0], 0.3, 1e-5);
  EXPECT_NEAR(x[1], -1.2, 1e-5);
  EXPECT_NEAR(x[2], 2.5, 1e-5);
  const double spread =
      *std::max_element(r.state.costs.begin(), r.state.costs.end()) - r.state.costs[0];
  EXPECT_LE(spread, 1e-12 * r.state.costs[0]);
  // One report per step, the first the initial simplex of 3 new points.
  ASSERT_EQ(r.history.size(), r.state.steps);
  EXPECT_EQ(r.history.front().polish_step, PolishStep::initial);
  EXPECT_EQ(r.history.front().evaluations, 3u);
  EXPECT_EQ(r.history.back().evaluations, r.state.evaluations);
}

TEST(NelderMead, RosenbrockReachesTheValleyFloor) {
  const Analytic p = rosenbrock();
  const NelderMead nm(budget(4000), cube(2, -2.0, 2.0));
  const std::vector<double> start{-1.2, 1.0};
  const PolishResult r = nm.run(p, one_thread(), start, standing_at(p, start));
  EXPECT_EQ(r.stop, PolishStop::converged);
  // f - 1 < 1e-8 gives |1 - x| < 1e-4 and |y - x^2| < 1e-5, so |y - 1| < 3e-4.
  EXPECT_LT(r.state.costs[0] - 1.0, 1e-8);
  const std::vector<double> x = best_of(r.state);
  EXPECT_NEAR(x[0], 1.0, 1e-4);
  EXPECT_NEAR(x[1], 1.0, 3e-4);
  bool expanded = false;
  bool contracted = false;
  bool reflected = false;
  for (const IterationReport& h : r.history) {
    expanded = expanded || h.polish_step == PolishStep::expand;
    contracted = contracted || h.polish_step == PolishStep::contract;
    reflected = reflected || h.polish_step == PolishStep::reflect;
  }
  EXPECT_TRUE(expanded && contracted && reflected);
}

TEST(NelderMead, StaysInTheBoxAndEndsOnTheBoundNearestAnOutsideMinimum) {
  const Analytic p = quadratic({7.0, 0.5, -0.5});  // x0's optimum lies beyond the upper bound 5
  const NelderMead nm(budget(3000), cube(3, -5.0, 5.0));
  const std::vector<double> start{5.0, -3.0, 3.0};  // on the bound: the simplex steps inwards
  PolishRunControl control;
  std::size_t observed = 0;
  control.observer = [&](const IterationReport&, const PolishState& s) {
    ++observed;
    for (double v : s.vertices) {
      ASSERT_GE(v, -5.0);
      ASSERT_LE(v, 5.0);
    }
  };
  const PolishResult r = nm.run(p, one_thread(), start, standing_at(p, start), control);
  EXPECT_EQ(observed, r.state.steps);
  const std::vector<double> x = best_of(r.state);
  EXPECT_NEAR(x[0], 5.0, 1e-5);
  EXPECT_LE(x[0], 5.0);
  EXPECT_NEAR(x[1], 0.5, 1e-5);
  EXPECT_NEAR(x[2], -0.5, 1e-5);
}

TEST(NelderMead, StopsAtItsBudget) {
  const Analytic p = rosenbrock();
  for (std::size_t n : {2u, 3u, 4u, 50u, 51u, 52u}) {
    const NelderMead nm(budget(n), cube(2, -2.0, 2.0));
    const std::vector<double> start{-1.2, 1.0};
    const PolishResult r = nm.run(p, one_thread(), start, standing_at(p, start));
    EXPECT_EQ(r.stop, PolishStop::evaluations) << n;
    // A step starts only while 3 evaluations remain: the polish ends within 3 of its budget.
    EXPECT_LE(r.state.evaluations, n);
    EXPECT_GT(r.state.evaluations + 3, n) << n;
    std::size_t counted = 2;  // the initial simplex
    for (std::size_t i = 1; i < r.history.size(); ++i)
      counted += r.history[i].evaluations - r.history[i - 1].evaluations;
    EXPECT_EQ(counted, r.state.evaluations);
  }
  EXPECT_THROW(NelderMead(budget(1), cube(2, -2.0, 2.0)), std::invalid_argument);
}

TEST(NelderMead, SpreadRuleIsRelativeOneEMinusTwelve) {
  // f = 1 + a x0 on [0, 1]: the initial simplex's spread is a * 0.05 (one 5 % step along x0).
  const auto run = [](double a) {
    const Analytic p(2, [a](std::span<const double> x) { return std::pair{1.0 + a * x[0], 0.0}; });
    const NelderMead nm(budget(200), cube(2, 0.0, 1.0));
    const std::vector<double> start{0.5, 0.5};
    return nm.run(p, one_thread(), start, standing_at(p, start));
  };
  const PolishResult flat = run(1e-11);  // spread 5e-13 <= 1e-12 * (1 + 5e-12): converged at once
  EXPECT_EQ(flat.stop, PolishStop::converged);
  EXPECT_EQ(flat.state.steps, 1u);
  EXPECT_EQ(flat.state.evaluations, 2u);
  const PolishResult sloped = run(1e-10);  // spread 5e-12: steps until it is resolved
  EXPECT_GT(sloped.state.steps, 1u);
  EXPECT_LT(sloped.state.vertices[0], 0.5);  // went downhill
}

TEST(NelderMead, DebsRulesKeepTheBestFeasible) {
  // min (x0 - 2)^2 + x1^2 subject to x0 <= 1: the constrained optimum is (1, 0).
  const Analytic p(2, [](std::span<const double> x) {
    return std::pair{(x[0] - 2.0) * (x[0] - 2.0) + x[1] * x[1], std::max(0.0, x[0] - 1.0)};
  });
  const NelderMead nm(budget(1500), cube(2, -3.0, 3.0));
  for (const std::vector<double>& start : {std::vector<double>{0.0, 1.0}, {2.5, 1.0}}) {
    PolishRunControl control;
    bool was_feasible = false;
    control.observer = [&](const IterationReport& r, const PolishState&) {
      // Once feasible, the best never becomes infeasible (Deb: feasible beats infeasible).
      if (was_feasible) {
        EXPECT_EQ(r.gbest_violation, 0.0) << "step " << r.iteration;
      }
      was_feasible = was_feasible || r.gbest_violation == 0.0;
    };
    const PolishResult r = nm.run(p, one_thread(), start, standing_at(p, start), control);
    EXPECT_EQ(r.state.violations[0], 0.0);
    EXPECT_NEAR(r.state.vertices[0], 1.0, 1e-4);
    EXPECT_NEAR(r.state.vertices[1], 0.0, 1e-3);
  }
}

TEST(NelderMead, ResumesFromAnyStepBitIdentically) {
  const Analytic p = rosenbrock();
  const NelderMead nm(budget(300), cube(2, -2.0, 2.0));
  const std::vector<double> start{-1.2, 1.0};
  std::vector<PolishState> states;
  PolishRunControl control;
  control.observer = [&](const IterationReport&, const PolishState& s) { states.push_back(s); };
  const PolishResult full = nm.run(p, one_thread(), start, standing_at(p, start), control);
  ASSERT_GT(states.size(), 20u);
  for (std::size_t k : {std::size_t{0}, std::size_t{7}, states.size() / 2, states.size() - 1}) {
    PolishRunControl again;
    again.resume = states[k];
    const PolishResult resumed = nm.run(p, one_thread(), start, standing_at(p, start), again);
    expect_same_polish(resumed.state, full.state);
    EXPECT_EQ(resumed.stop, full.stop);
    const std::vector<IterationReport> tail(
        full.history.begin() + static_cast<std::ptrdiff_t>(k + 1), full.history.end());
    expect_same_history(resumed.history, tail);
  }
}

// ---------------------------------------------------------------------------------------------
// Paper rig through run_tuning

/// A short paper-rig job with a polish: 8 particles x 4 iterations, then 60 evaluations.
JobSpec polished_spec(std::size_t evaluations = 60) {
  JobSpec spec;
  spec.simulation.duration = 0.3;
  spec.tuner.pso.particles = 8;
  spec.tuner.pso.iterations = 4;
  spec.tuner.pso.seed = 11;
  NelderMeadSettings s;
  s.evaluations = evaluations;
  spec.tuner.polish = s;
  return spec;
}

void expect_same_outcome(const TuningOutcome& a, const TuningOutcome& b) {
  expect_same_history(a.history, b.history);
  ASSERT_EQ(a.history.size(), b.history.size());
  for (std::size_t i = 0; i < a.history.size(); ++i) {
    EXPECT_EQ(a.history[i].phase, b.history[i].phase);
    EXPECT_EQ(a.history[i].polish_step, b.history[i].polish_step);
  }
  ASSERT_TRUE(a.swarm && b.swarm);
  expect_same_state(*a.swarm, *b.swarm);
  ASSERT_EQ(a.swarm->polish.has_value(), b.swarm->polish.has_value());
  if (a.swarm->polish) expect_same_polish(*a.swarm->polish, *b.swarm->polish);
  EXPECT_TRUE(same_bits(a.best.evaluation.cost, b.best.evaluation.cost));
  EXPECT_TRUE(same_bits(a.best.controller.gains.kp, b.best.controller.gains.kp));
  EXPECT_TRUE(same_bits(a.best.controller.gains.ki, b.best.controller.gains.ki));
  EXPECT_TRUE(same_bits(a.best.controller.gains.kd, b.best.controller.gains.kd));
  EXPECT_EQ(a.evaluations, b.evaluations);
  EXPECT_EQ(a.stop, b.stop);
  ASSERT_EQ(a.polish.has_value(), b.polish.has_value());
  if (a.polish) {
    EXPECT_EQ(a.polish->evaluations, b.polish->evaluations);
    EXPECT_EQ(a.polish->stop, b.polish->stop);
    EXPECT_TRUE(same_bits(a.polish->cost_after, b.polish->cost_after));
  }
}

const TuningOutcome& reference_outcome() {
  static const TuningOutcome r = [] {
    TuningControl c;
    c.threads = 1;
    return run_tuning(polished_spec(), c);
  }();
  return r;
}

TEST(PolishedJob, CostAtMostTheSwarmsGbestAndHistoryMarked) {
  const TuningOutcome& o = reference_outcome();
  ASSERT_TRUE(o.polish && o.swarm && o.swarm->polish);
  EXPECT_LE(o.best.evaluation.cost, o.swarm->gbest_cost);
  EXPECT_TRUE(same_bits(o.polish->cost_before, o.swarm->gbest_cost));
  EXPECT_TRUE(same_bits(o.polish->cost_after, o.best.evaluation.cost));
  EXPECT_EQ(o.polish->budget, 60u);
  EXPECT_LE(o.polish->evaluations, 60u);
  EXPECT_EQ(o.evaluations, 32 + o.polish->evaluations);
  const PolishState& p = *o.swarm->polish;
  EXPECT_EQ(p.pso_iteration, 4u);
  EXPECT_EQ(p.pso_evaluations, 32u);
  EXPECT_EQ(o.swarm->iteration, 4 + p.steps);
  ASSERT_EQ(o.history.size(), 4 + p.steps);
  for (std::size_t i = 0; i < o.history.size(); ++i) {
    const IterationReport& r = o.history[i];
    EXPECT_EQ(r.iteration, i + 1);
    EXPECT_EQ(r.phase, i < 4 ? TuningPhase::pso : TuningPhase::polish);
    EXPECT_EQ(r.polish_step.has_value(), i >= 4);
  }
  EXPECT_EQ(o.history[4].polish_step, PolishStep::initial);
  EXPECT_EQ(o.history[4].evaluations, 32u + 3u);
  // The polish found something better than the swarm's 4 iterations did.
  EXPECT_LT(o.polish->cost_after, o.polish->cost_before);

  // Without polish: the same swarm, no marks, no polish object.
  JobSpec plain = polished_spec();
  plain.tuner.polish.reset();
  TuningControl c;
  c.threads = 1;
  const TuningOutcome q = run_tuning(plain, c);
  EXPECT_FALSE(q.polish);
  ASSERT_EQ(q.history.size(), 4u);
  for (const IterationReport& r : q.history) EXPECT_FALSE(r.phase || r.polish_step);
  EXPECT_TRUE(same_bits(q.swarm->gbest_cost, o.swarm->gbest_cost));
  const json doc = wire::to_json(q, plain, {});
  EXPECT_FALSE(doc.contains("polish"));
  EXPECT_FALSE(doc.at("history").at(0).contains("phase"));
}

TEST(PolishedJob, BitIdenticalForOneTwoAndEightThreads) {
  for (std::size_t threads : {2u, 8u}) {
    TuningControl c;
    c.threads = threads;
    const TuningOutcome o = run_tuning(polished_spec(), c);
    SCOPED_TRACE(threads);
    expect_same_outcome(o, reference_outcome());
  }
}

TEST(PolishedJob, ResumedMidPolishFromTheJsonCheckpointEndsBitIdentically) {
  const TuningOutcome& full = reference_outcome();
  // Every checkpoint the observer is given, through JSON as a store keeps it.
  std::vector<json> checkpoints;
  std::vector<IterationReport> reports;
  TuningControl c;
  c.threads = 2;
  c.on_iteration = [&](const IterationReport& r, const SwarmState& s) {
    reports.push_back(r);
    checkpoints.push_back(wire::to_json(s));
  };
  const TuningOutcome observed = run_tuning(polished_spec(), c);
  expect_same_outcome(observed, full);
  expect_same_history(reports, full.history);
  ASSERT_GT(checkpoints.size(), 8u);
  EXPECT_FALSE(checkpoints[3].contains("polish"));  // the swarm's last iteration
  for (std::size_t k : {std::size_t{3}, std::size_t{4}, std::size_t{6}, checkpoints.size() - 2}) {
    SCOPED_TRACE(k);
    const SwarmState restored = wire::swarm_state_from_json(checkpoints[k]);
    EXPECT_EQ(restored.polish.has_value(), k >= 4);
    EXPECT_EQ(restored.iteration, k + 1);
    TuningControl again;
    again.threads = 1;
    again.resume = restored;
    std::vector<IterationReport> later;
    again.on_iteration = [&](const IterationReport& r, const SwarmState&) { later.push_back(r); };
    const TuningOutcome resumed = run_tuning(polished_spec(), again);
    // The resumed call reports what followed the checkpoint; the rest is the same bits.
    const std::vector<IterationReport> tail(
        full.history.begin() + static_cast<std::ptrdiff_t>(k + 1), full.history.end());
    expect_same_history(resumed.history, tail);
    expect_same_history(later, tail);
    ASSERT_TRUE(resumed.swarm && resumed.swarm->polish);
    expect_same_state(*resumed.swarm, *full.swarm);
    expect_same_polish(*resumed.swarm->polish, *full.swarm->polish);
    EXPECT_TRUE(same_bits(resumed.best.evaluation.cost, full.best.evaluation.cost));
    EXPECT_EQ(resumed.evaluations, full.evaluations);
    ASSERT_TRUE(resumed.polish);
    EXPECT_EQ(resumed.polish->evaluations, full.polish->evaluations);
  }
}

TEST(PolishedJob, CancelledDuringThePolishKeepsItsBestSoFar) {
  CancelToken token;
  TuningControl c;
  c.threads = 1;
  c.cancel = token;
  c.on_iteration = [&](const IterationReport& r, const SwarmState&) {
    if (r.iteration == 6) token.cancel();  // after the polish's second step
  };
  const TuningOutcome o = run_tuning(polished_spec(), c);
  EXPECT_EQ(o.stop, StopReason::cancelled);
  ASSERT_TRUE(o.polish);
  EXPECT_EQ(o.polish->stop, PolishStop::cancelled);
  ASSERT_EQ(o.history.size(), 6u);
  EXPECT_TRUE(same_bits(o.best.evaluation.cost, o.polish->cost_after));
  EXPECT_TRUE(same_bits(o.polish->cost_after, o.history.back().gbest_cost));
  EXPECT_FALSE(o.recheck);
}

TEST(PolishedJob, RobustJobPolishesTheAggregateTheSwarmMinimised) {
  // The polish runs on whatever Problem the swarm ran: here the mean over two plants.
  const JobSpec spec = wire::parse_job_spec(json{
      {"simulation", {{"duration", 0.2}}},
      {"scenarios", {{{"M", 40}}, {{"M", 80}}}},
      {"tuner",
       {{"particles", 6}, {"iterations", 3}, {"seed", 4}, {"polish", {{"evaluations", 24}}}}}});
  TuningControl one;
  one.threads = 1;
  const TuningOutcome a = run_tuning(spec, one);
  TuningControl two;
  two.threads = 2;
  const TuningOutcome b = run_tuning(spec, two);
  expect_same_outcome(a, b);
  ASSERT_TRUE(a.polish && a.robust);
  EXPECT_LE(a.polish->cost_after, a.polish->cost_before);
  const json doc = wire::to_json(a, spec, {});
  EXPECT_EQ(doc.at("cost"), doc.at("polish").at("cost_after"));  // the aggregate, polished
  EXPECT_EQ(doc.at("aggregate").at("cost"), doc.at("polish").at("cost_after"));
}

// ---------------------------------------------------------------------------------------------
// JSON

TEST(PolishJson, SpecKeyRoundTripsAndBadValuesNameTheirPath) {
  const JobSpec s = wire::parse_job_spec(
      json{{"tuner", {{"polish", {{"method", "nelder_mead"}, {"evaluations", 150}}}}}});
  ASSERT_TRUE(s.tuner.polish);
  EXPECT_EQ(s.tuner.polish->evaluations, 150u);
  const json normalised = wire::to_json(s);
  EXPECT_EQ(normalised.at("tuner").at("polish"),
            (json{{"method", "nelder_mead"}, {"evaluations", 150}}));
  EXPECT_FALSE(wire::to_json(wire::parse_job_spec(json::object())).at("tuner").contains("polish"));
  // Counted in the plant-steps budget: 150 more runs of T/h.
  JobSpec plain = s;
  plain.tuner.polish.reset();
  EXPECT_DOUBLE_EQ(plant_steps_per_job(s) - plant_steps_per_job(plain),
                   150.0 * plant_steps_per_simulation(s));

  const auto error_of = [](const json& tuner) {
    try {
      (void)wire::parse_job_spec(json{{"tuner", tuner}});
    } catch (const wire::SpecError& e) {
      return std::pair{e.path(), e.code()};
    }
    return std::pair{std::string("(accepted)"), std::string()};
  };
  using P = std::pair<std::string, std::string>;
  EXPECT_EQ(error_of({{"polish", {{"method", "simplex"}}}}),
            (P{"/tuner/polish/method", "invalid_value"}));
  EXPECT_EQ(error_of({{"polish", {{"evaluations", 0}}}}),
            (P{"/tuner/polish/evaluations", "out_of_range"}));
  EXPECT_EQ(error_of({{"polish", {{"evaluations", 2}}}}),  // 3 tuned dimensions
            (P{"/tuner/polish/evaluations", "out_of_range"}));
  EXPECT_EQ(error_of({{"polish", {{"evaluations", 2.5}}}}),
            (P{"/tuner/polish/evaluations", "wrong_type"}));
  EXPECT_EQ(error_of({{"polish", {{"steps", 3}}}}), (P{"/tuner/polish/steps", "unknown_key"}));
  EXPECT_EQ(error_of({{"polish", 5}}), (P{"/tuner/polish", "wrong_type"}));
  EXPECT_EQ(error_of({{"method", "ziegler_nichols"}, {"polish", json::object()}}),
            (P{"/tuner/polish", "invalid_value"}));
  EXPECT_EQ(error_of({{"polish", {{"evaluations", 1000000}}}}).second, "over_limit");
}

TEST(PolishJson, ResultAndHistoryFollowTheContract) {
  const TuningOutcome& o = reference_outcome();
  const json doc = wire::to_json(o, polished_spec(), {});
  const json& p = doc.at("polish");
  EXPECT_EQ(p.at("method"), "nelder_mead");
  EXPECT_EQ(p.at("budget"), 60);
  EXPECT_EQ(p.at("evaluations"), o.polish->evaluations);
  EXPECT_EQ(p.at("cost_before"), o.swarm->gbest_cost);
  EXPECT_EQ(p.at("cost_after"), doc.at("cost"));
  EXPECT_EQ(p.at("stop"), to_string(o.polish->stop));
  EXPECT_EQ(doc.at("iterations"), 4);
  EXPECT_EQ(doc.at("gbest_cost"), o.swarm->gbest_cost);
  EXPECT_EQ(doc.at("evaluations"), o.evaluations);
  const json& h = doc.at("history");
  ASSERT_EQ(h.size(), o.history.size());
  EXPECT_EQ(h.at(0).at("phase"), "pso");
  EXPECT_FALSE(h.at(0).contains("step"));
  EXPECT_EQ(h.at(4).at("phase"), "polish");
  EXPECT_EQ(h.at(4).at("step"), "initial");
  EXPECT_EQ(h.at(4).at("iteration"), 5);
  for (std::size_t i = 5; i < h.size(); ++i) {
    const std::string step = h.at(i).at("step");
    EXPECT_TRUE(step == "reflect" || step == "expand" || step == "contract" || step == "shrink")
        << step;
  }
  // A checkpoint without "polish" (older, or before the polish) still reads.
  json old = wire::to_json(*o.swarm);
  ASSERT_TRUE(old.contains("polish"));
  EXPECT_EQ(old.at("polish").at("steps"), o.swarm->polish->steps);
  old.erase("polish");
  EXPECT_FALSE(wire::swarm_state_from_json(old).polish);
  json bad = wire::to_json(*o.swarm);
  bad["polish"]["costs"].erase(0);
  try {
    (void)wire::swarm_state_from_json(bad);
    ADD_FAILURE() << "a polish object with a missing cost was accepted";
  } catch (const wire::SpecError& e) {
    EXPECT_EQ(e.path(), "/polish/costs");
  }
}

// ---------------------------------------------------------------------------------------------
// The real server, killed during the polish

/// 4 x 3 PSO iterations, then a polish of 300 evaluations of 1 s simulations: a few seconds of
/// polishing on two threads, so the kill lands in it.
const json kServerSpec = {{"name", "polish crash test"},
                          {"simulation", {{"duration", 1.0}}},
                          {"tuner",
                           {{"particles", 4},
                            {"iterations", 3},
                            {"seed", 3},
                            {"polish", {{"method", "nelder_mead"}, {"evaluations", 300}}}}}};

json get(httplib::Client& c, const std::string& path) {
  const auto r = c.Get(path.c_str());
  if (!r) {
    ADD_FAILURE() << "GET " << path << ": " << httplib::to_string(r.error());
    return json();
  }
  return json::parse(r->body);
}

TEST(PolishServer, Kill9DuringThePolishResumesBitIdentically) {
  TempDir dir;
  const std::string spec_path = dir.file("spec.json");
  write_bytes(spec_path, kServerSpec.dump());
  EhatuneProcess tune({"tune", spec_path, "--quiet", "--threads", "1"});
  const std::string out = tune.read_all();
  ASSERT_EQ(tune.wait(), 0) << tune.log();
  json expected = json::parse(out);
  expected.erase("elapsed_seconds");
  ASSERT_TRUE(expected.contains("polish"));
  const std::size_t entries = expected.at("history").size();
  ASSERT_GT(entries, 20u);

  const std::string db = dir.file("jobs.db");
  std::string id;
  json seen;
  {
    ServeOnDatabase serve(db, {"--threads", "2"});
    ASSERT_GT(serve.port(), 0) << serve.process().seen() << serve.process().log();
    auto client = serve.client();
    id = submit(client, kServerSpec);
    // Until a few polish steps are recorded: phase "polish", iteration past the PSO's 3.
    const auto deadline = std::chrono::steady_clock::now() + 60s;
    do {
      seen = get(client, "/v1/jobs/" + id);
      if (seen.at("progress").at("iteration").get<std::size_t>() >= 8) break;
      std::this_thread::sleep_for(2ms);
    } while (std::chrono::steady_clock::now() < deadline);
    serve.process().kill9();
  }
  ASSERT_EQ(seen.at("status"), "running") << seen.dump();
  const std::size_t at = seen.at("progress").at("iteration").get<std::size_t>();
  ASSERT_GE(at, 8u);
  ASSERT_LT(at, entries) << "the job finished before the kill";
  EXPECT_EQ(seen.at("progress").at("phase"), "polish") << seen.dump();
  EXPECT_EQ(seen.at("progress").at("iterations"), 3);

  ServeOnDatabase serve(db, {"--threads", "2"});
  ASSERT_GT(serve.port(), 0) << serve.process().seen() << serve.process().log();
  EXPECT_NE(serve.process().seen().find("resumed 1"), std::string::npos) << serve.process().seen();
  auto client = serve.client();
  const auto deadline = std::chrono::steady_clock::now() + 120s;
  json job;
  do {
    job = get(client, "/v1/jobs/" + id);
    if (is_finished(job)) break;
    std::this_thread::sleep_for(10ms);
  } while (std::chrono::steady_clock::now() < deadline);
  ASSERT_EQ(job.at("status"), "succeeded") << job.dump();
  EXPECT_FALSE(job.at("progress").contains("phase"));
  json result = get(client, "/v1/jobs/" + id + "/result");
  result.erase("elapsed_seconds");
  EXPECT_EQ(result.at("polish"), expected.at("polish"));
  EXPECT_EQ(result.at("history"), expected.at("history"));
  EXPECT_EQ(result, expected);
  EXPECT_EQ(get(client, "/v1/jobs/" + id + "/history?since=0").at("history"),
            expected.at("history"));
  std::cout << "  killed at history entry " << at << " of " << entries << "\n";
}

}  // namespace
}  // namespace ehatune::test
