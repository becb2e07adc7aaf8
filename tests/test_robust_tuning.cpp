// Robust tuning over plant scenarios (docs/model.md "Scenarios"): per-scenario costs of the final
// gains equal separate run_simulation() of each scenario's plant bit for bit, the aggregate is
// their mean / max / CVaR computed here independently, the Latin hypercube hits every stratum
// once and comes from the seed, results are bit-identical for 1, 2 and 8 threads and across an
// exported swarm, constraints hold (and are summed) over every scenario, bad specs are a 400
// naming the path, and a kill -9 of the real server mid-job resumes bit-identically.
// Small budgets throughout (0.05 s runs; the kill test about 2 s of work).

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <functional>
#include <nlohmann/json.hpp>
#include <numeric>
#include <set>
#include <thread>

#include "bitwise_equality.hpp"
#include "ehatune/core/robust.hpp"
#include "ehatune/wire/documents.hpp"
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

TuningControl on_threads(std::size_t threads) {
  TuningControl c;
  c.threads = threads;
  return c;
}

/// Bits of a double, for exact comparisons that also tell -0 from 0.
std::uint64_t bits(double v) {
  std::uint64_t u = 0;
  std::memcpy(&u, &v, sizeof u);
  return u;
}

/// Three listed plants around the reference rig, a 0.05 s step, 6 particles x 4 iterations.
json three_scenarios(const json& objective = json::object()) {
  json spec{{"simulation", {{"duration", 0.05}}},
            {"scenarios", {{{"M", 40}}, {{"M", 80}, {"beta", 5e8}}, {{"B", 6000}, {"Ps", 8e6}}}},
            {"tuner", {{"particles", 6}, {"iterations", 4}, {"seed", 3}}}};
  if (!objective.empty()) spec["objective"] = objective;
  return spec;
}

/// What the test expects of scenario `s` of `spec`, built here from the spec's plant and the
/// overrides by hand: the rig with the overrides, the SMC's nominal model that of the nominal
/// rig, the given final controller.
JobSpec separate_job(const JobSpec& spec, const std::vector<std::pair<std::string, double>>& set,
                     const ControllerParams& final_params) {
  JobSpec one = spec;
  one.scenarios.clear();
  one.uncertainty = Uncertainty{};
  one.plant.nominal = derive_nominal(spec.plant.rig);
  for (const auto& [name, value] : set) {
    if (name == "M") one.plant.rig.M = value;
    if (name == "beta") one.plant.rig.beta = value;
    if (name == "B") one.plant.rig.B = value;
    if (name == "Ps") one.plant.rig.Ps = value;
    if (name == "K_v") one.plant.rig.K_v = value;
  }
  one.controller.type = final_params.type;
  one.controller.gains = final_params.gains;
  one.controller.smc = final_params.smc;
  return one;
}

const std::vector<std::vector<std::pair<std::string, double>>> kListed = {
    {{"M", 40.0}}, {{"M", 80.0}, {"beta", 5e8}}, {{"B", 6000.0}, {"Ps", 8e6}}};

/// The mean, max and CVaR (mean of the ceil(alpha S) largest) of `c`, written out here.
double expected_aggregate(const std::string& method, std::vector<double> c, double alpha) {
  if (method == "mean") return (c[0] + c[1] + c[2]) / 3.0;
  if (method == "worst") return std::max({c[0], c[1], c[2]});
  std::sort(c.rbegin(), c.rend());
  const auto k = static_cast<std::size_t>(std::ceil(alpha * 3.0 - 1e-12));
  double sum = 0.0;
  for (std::size_t i = 0; i < k; ++i) sum += c[i];
  return sum / static_cast<double>(k);
}

struct AggregateCase {
  std::string method;
  double alpha;
};

class RobustAggregate : public ::testing::TestWithParam<AggregateCase> {};

TEST_P(RobustAggregate, PerScenarioCostsAreSeparateRunsAndTheCostTheirAggregate) {
  const AggregateCase a = GetParam();
  json objective{{"aggregate", a.method}};
  if (a.method == "cvar") objective["alpha"] = a.alpha;
  const JobSpec spec = wire::parse_job_spec(three_scenarios(objective));
  const TuningOutcome out = run_tuning(spec, on_threads(2));
  ASSERT_TRUE(out.robust.has_value());
  ASSERT_EQ(out.robust->scenarios.size(), 3u);
  const json result = wire::to_json(out, spec);

  std::vector<double> costs;
  for (std::size_t s = 0; s < 3; ++s) {
    const SimulationOutcome alone =
        run_simulation(separate_job(spec, kListed[s], out.best.controller));
    const ScenarioOutcome& got = out.robust->scenarios[s];
    EXPECT_EQ(bits(got.evaluation.cost), bits(alone.evaluation.cost)) << "scenario " << s;
    EXPECT_EQ(got.result.status, alone.result.status);
    EXPECT_EQ(got.result.plant_steps, alone.result.plant_steps);
    EXPECT_EQ(bits(got.result.metrics.rmse), bits(alone.result.metrics.rmse));
    EXPECT_EQ(bits(got.result.metrics.chattering), bits(alone.result.metrics.chattering));
    // The document says the same.
    const json& doc = result.at("scenarios").at(s);
    EXPECT_EQ(doc.at("index"), s);
    EXPECT_EQ(doc.at("source"), "list");
    EXPECT_EQ(bits(doc.at("cost").get<double>()), bits(alone.evaluation.cost));
    EXPECT_EQ(doc.at("metrics"), wire::to_json(alone.result.metrics));
    EXPECT_EQ(doc.at("status"), "ok");
    json plant = json::object();
    for (const auto& [name, value] : kListed[s]) plant[name] = value;
    EXPECT_EQ(doc.at("plant"), plant);
    costs.push_back(alone.evaluation.cost);
  }
  const double expected = expected_aggregate(a.method, costs, a.alpha);
  EXPECT_EQ(bits(out.robust->cost), bits(expected));
  EXPECT_EQ(bits(result.at("cost").get<double>()), bits(expected));
  // What the swarm minimised is that aggregate: its gbest is the same number, evaluated in lanes.
  EXPECT_EQ(bits(out.swarm->gbest_cost), bits(expected));
  EXPECT_EQ(bits(out.history.back().gbest_cost), bits(expected));
  EXPECT_EQ(result.at("aggregate").at("method"), a.method);
  EXPECT_EQ(result.at("aggregate").at("count"), 3);
  EXPECT_EQ(result.at("aggregate").at("alpha"), a.method == "cvar" ? json(a.alpha) : json());
  // Metrics, trace and status stay the nominal plant's run.
  const SimulationOutcome nominal = run_simulation([&] {
    JobSpec one = spec;
    one.scenarios.clear();
    one.controller.gains = out.best.controller.gains;
    return one;
  }());
  EXPECT_EQ(result.at("metrics"), wire::to_json(nominal.result.metrics));
  EXPECT_EQ(result.at("trace"), wire::trace_to_json(nominal.result.trace));
  // The client's reader (wire/documents) reads the same numbers back.
  const wire::doc::TuningResult read = wire::doc::tuning_result_from_json(result);
  ASSERT_TRUE(read.aggregate.has_value());
  EXPECT_EQ(bits(read.aggregate->cost), bits(expected));
  EXPECT_EQ(read.aggregate->count, 3u);
  ASSERT_EQ(read.scenarios.size(), 3u);
  for (std::size_t s = 0; s < 3; ++s) EXPECT_EQ(bits(read.scenarios[s].cost), bits(costs[s]));
  EXPECT_EQ(bits(read.cost), bits(expected));
  // The normalised spec keeps the scenarios and reads back to itself.
  const json normalised = wire::to_json(spec);
  EXPECT_EQ(normalised.at("scenarios").size(), 3u);
  EXPECT_EQ(normalised.at("objective").at("aggregate"), a.method);
  EXPECT_EQ(wire::to_json(wire::parse_job_spec(normalised)), normalised);
}

INSTANTIATE_TEST_SUITE_P(Aggregates, RobustAggregate,
                         ::testing::Values(AggregateCase{"mean", 1.0}, AggregateCase{"worst", 1.0},
                                           AggregateCase{"cvar", 0.5}, AggregateCase{"cvar", 0.2}),
                         [](const auto& param_info) {
                           return param_info.param.method +
                                  std::to_string(static_cast<int>(param_info.param.alpha * 10));
                         });

TEST(RobustProblem, LanesOfCandidateScenarioPairsMatchTheScalarPathBitForBit) {
  JobSpec spec = wire::parse_job_spec(three_scenarios({{"aggregate", "worst"}}));
  spec.objective.constraints = {Constraint{Metric::overshoot, true, 2.0}};
  const RobustTuningProblem problem = make_robust_problem(spec);
  EXPECT_EQ(problem.preferred_batch(), lane_group_width() / std::gcd(lane_group_width(), 3));
  const SearchBox box = problem.mapping().box();
  Rng rng(5, 0);
  const std::size_t n = 7;
  std::vector<double> xs;
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t d = 0; d < box.dimension(); ++d)
      xs.push_back(rng.uniform(box.lower[d], box.upper[d]));
  }
  std::vector<Evaluation> lanes(n);
  problem.evaluate_batch(xs, lanes, CancelToken{});
  for (std::size_t i = 0; i < n; ++i) {
    const std::span<const double> x(xs.data() + i * box.dimension(), box.dimension());
    const Evaluation scalar = problem.evaluate(x);
    EXPECT_EQ(bits(lanes[i].cost), bits(scalar.cost)) << i;
    EXPECT_EQ(bits(lanes[i].violation), bits(scalar.violation)) << i;
    EXPECT_EQ(lanes[i].status, scalar.status) << i;
    EXPECT_EQ(lanes[i].plant_steps, scalar.plant_steps) << i;
    // Violation and plant steps are the scenarios' sums, the cost their max.
    const std::vector<Evaluation> per = problem.evaluate_scenarios(x);
    EXPECT_EQ(bits(scalar.violation), bits(per[0].violation + per[1].violation + per[2].violation));
    EXPECT_EQ(scalar.plant_steps, per[0].plant_steps + per[1].plant_steps + per[2].plant_steps);
    EXPECT_EQ(bits(scalar.cost), bits(std::max({per[0].cost, per[1].cost, per[2].cost})));
  }
}

TEST(Aggregate, CvarTakesTheCeilOfAlphaSLargest) {
  const std::vector<double> c{1.0, 5.0, 3.0, 4.0, 2.0, 6.0, 0.5, 7.0, 8.0, 9.0};
  EXPECT_EQ(cvar_count(10, 0.3), 3u);  // 0.3 x 10 is 3.0000000000000004 in doubles
  EXPECT_EQ(cvar_count(10, 0.31), 4u);
  EXPECT_EQ(cvar_count(3, 0.01), 1u);
  EXPECT_EQ(cvar_count(3, 1.0), 3u);
  EXPECT_EQ(aggregate_costs(c, Aggregate::cvar, 0.3), (9.0 + 8.0 + 7.0) / 3.0);
  EXPECT_EQ(aggregate_costs(c, Aggregate::cvar, 1.0), aggregate_costs(c, Aggregate::mean, 1.0));
  EXPECT_EQ(aggregate_costs(c, Aggregate::worst, 1.0), 9.0);
  EXPECT_THROW((void)aggregate_costs({}, Aggregate::mean, 1.0), std::invalid_argument);
  EXPECT_THROW((void)aggregate_costs(c, Aggregate::cvar, 0.0), std::invalid_argument);
}

// ------------------------------------------------------------------------------------------
// Latin hypercube

TEST(LatinHypercube, EachParameterHitsEveryStratumOnceReproducibly) {
  const std::vector<UncertainParameter> ranges{
      {"beta", 5e8, 9e8}, {"M", 40.0, 80.0}, {"K_v", 1e-8, 1.4e-8}};
  for (const std::size_t samples : {1u, 2u, 7u, 16u, 64u}) {
    const auto points = latin_hypercube(ranges, samples, 11);
    ASSERT_EQ(points.size(), samples);
    for (std::size_t d = 0; d < ranges.size(); ++d) {
      std::set<std::size_t> strata;
      for (const auto& p : points) {
        ASSERT_EQ(p.size(), ranges.size());
        ASSERT_GE(p[d], ranges[d].lower);
        ASSERT_LE(p[d], ranges[d].upper);
        const double t = (p[d] - ranges[d].lower) / (ranges[d].upper - ranges[d].lower);
        strata.insert(
            std::min(samples - 1, static_cast<std::size_t>(t * static_cast<double>(samples))));
      }
      EXPECT_EQ(strata.size(), samples) << ranges[d].parameter << " with S = " << samples;
    }
    EXPECT_EQ(latin_hypercube(ranges, samples, 11), points);  // the seed fixes it, bit for bit
    if (samples > 1) {
      EXPECT_NE(latin_hypercube(ranges, samples, 12), points);
    }
  }
}

TEST(LatinHypercube, TheJobsScenariosAreTheListThenTheSamplesFromTheTunerSeed) {
  json doc = three_scenarios();
  doc["uncertainty"] = {{"M", {40, 80}}, {"beta", {5e8, 9e8}}, {"samples", 5}};
  const JobSpec spec = wire::parse_job_spec(doc);
  const std::vector<Scenario> s = job_scenarios(spec);
  ASSERT_EQ(s.size(), 8u);
  EXPECT_EQ(s[1].rig.M, 80.0);
  EXPECT_EQ(s[1].rig.beta, 5e8);
  EXPECT_EQ(s[1].rig.B, RigParams{}.B);
  const std::vector<UncertainParameter> ranges = {{"beta", 5e8, 9e8}, {"M", 40, 80}};
  const auto points = latin_hypercube(ranges, 5, 3);  // canonical order: beta before M
  for (std::size_t k = 0; k < 5; ++k) {
    EXPECT_EQ(s[3 + k].source, ScenarioSource::uncertainty);
    EXPECT_EQ(s[3 + k].index, 3 + k);
    EXPECT_EQ(bits(s[3 + k].rig.beta), bits(points[k][0]));
    EXPECT_EQ(bits(s[3 + k].rig.M), bits(points[k][1]));
    // The controller does not know the plant it meets: the nominal rig's model everywhere.
    EXPECT_EQ(bits(s[3 + k].nominal.b), bits(derive_nominal(RigParams{}).b));
  }
  doc["tuner"]["seed"] = 4;
  const std::vector<Scenario> other = job_scenarios(wire::parse_job_spec(doc));
  EXPECT_NE(other[3].rig.M, s[3].rig.M);
  EXPECT_EQ(other[0].rig.M, s[0].rig.M);
}

// ------------------------------------------------------------------------------------------
// Determinism

/// A robust job with listed and sampled scenarios, and a constraint.
json mixed_spec() {
  json doc = three_scenarios({{"aggregate", "cvar"}, {"alpha", 0.5}});
  doc["scenarios"] = {{{"M", 40}}, json::object()};
  doc["uncertainty"] = {{"beta", {5e8, 9e8}}, {"K_v", {1e-8, 1.4e-8}}, {"samples", 3}};
  doc["tuner"]["iterations"] = 6;
  doc["tuner"]["constraints"] = {{"overshoot", {{"max", 5}}}};
  return doc;
}

json without_elapsed(json j) {
  j.erase("elapsed_seconds");
  return j;
}

TEST(RobustDeterminism, BitIdenticalForOneTwoAndEightThreads) {
  const JobSpec spec = wire::parse_job_spec(mixed_spec());
  const json one = without_elapsed(wire::to_json(run_tuning(spec, on_threads(1)), spec));
  for (const std::size_t threads : {2u, 8u}) {
    const TuningOutcome out = run_tuning(spec, on_threads(threads));
    EXPECT_EQ(without_elapsed(wire::to_json(out, spec)), one) << threads << " threads";
  }
  EXPECT_EQ(one.at("scenarios").size(), 5u);
  EXPECT_EQ(one.at("scenarios").at(2).at("source"), "uncertainty");
}

TEST(RobustDeterminism, AResumedSwarmFinishesBitIdentically) {
  const JobSpec spec = wire::parse_job_spec(mixed_spec());
  std::vector<SwarmState> states;
  TuningControl control = on_threads(2);
  control.on_iteration = [&](const IterationReport&, const SwarmState& s) { states.push_back(s); };
  const TuningOutcome whole = run_tuning(spec, control);
  ASSERT_EQ(states.size(), 6u);
  const json expected = without_elapsed(wire::to_json(whole, spec));
  for (const std::size_t k : {1u, 4u}) {
    TuningControl resume = on_threads(2);
    // Through the checkpoint's JSON text, as the job manager stores it.
    resume.resume = wire::swarm_state_from_json(json::parse(wire::to_json(states[k - 1]).dump()));
    const TuningOutcome rest = run_tuning(spec, resume);
    std::vector<json> earlier;
    for (std::size_t i = 0; i < k; ++i) {
      earlier.push_back(wire::to_json(whole.history[i], ParameterMapping(spec.tuner.dimensions)));
    }
    EXPECT_EQ(without_elapsed(wire::to_json(rest, spec, earlier)), expected) << "after " << k;
  }
}

TEST(RobustDeterminism, AnAggregateWithoutScenariosIsTheOnePlantJob) {
  const json plain = small_spec(4, 3, 0.05);
  json worst = plain;
  worst["objective"] = {{"aggregate", "worst"}};
  const JobSpec a = wire::parse_job_spec(plain);
  const JobSpec b = wire::parse_job_spec(worst);
  const json ra = without_elapsed(wire::to_json(run_tuning(a, on_threads(2)), a));
  json rb = without_elapsed(wire::to_json(run_tuning(b, on_threads(2)), b));
  EXPECT_FALSE(rb.contains("scenarios"));
  EXPECT_FALSE(rb.contains("aggregate"));
  EXPECT_EQ(rb.at("spec").at("objective").at("aggregate"), "worst");
  rb["spec"]["objective"].erase("aggregate");
  EXPECT_EQ(rb, ra);
  // And a job without any of it writes none of the new keys.
  EXPECT_FALSE(ra.at("spec").contains("scenarios"));
  EXPECT_FALSE(ra.at("spec").contains("uncertainty"));
  EXPECT_FALSE(ra.at("spec").at("objective").contains("aggregate"));
}

// ------------------------------------------------------------------------------------------
// Constraints in every scenario

TEST(RobustConstraints, ViolationsAreSummedOverScenariosAndFeasibleNeedsThemAll) {
  // A rise time nobody reaches: infeasible everywhere, gbest the least total violation.
  json doc = three_scenarios();
  doc["tuner"]["constraints"] = {{"rise_time", {{"max", 1e-4}}}};
  const JobSpec spec = wire::parse_job_spec(doc);
  const TuningOutcome out = run_tuning(spec, on_threads(2));
  const json result = wire::to_json(out, spec);
  double total = 0.0;
  for (std::size_t s = 0; s < 3; ++s) {
    const SimulationOutcome alone =
        run_simulation(separate_job(spec, kListed[s], out.best.controller));
    const ScenarioOutcome& got = out.robust->scenarios[s];
    EXPECT_EQ(bits(got.evaluation.violation), bits(alone.evaluation.violation));
    EXPECT_GT(got.evaluation.violation, 0.0);
    const json& c = result.at("scenarios").at(s).at("constraints").at("rise_time").at("max");
    EXPECT_EQ(c.at("limit"), 1e-4);
    EXPECT_EQ(bits(c.at("violation").get<double>()), bits(alone.evaluation.violation));
    EXPECT_FALSE(result.at("scenarios").at(s).at("feasible").get<bool>());
    total += alone.evaluation.violation;
  }
  EXPECT_EQ(bits(out.swarm->gbest_violation), bits(total));
  EXPECT_FALSE(result.at("feasible").get<bool>());
  EXPECT_FALSE(result.at("warnings").empty());

  // A loose overshoot bound: met in every scenario, so the job is feasible.
  doc["tuner"]["constraints"] = {{"overshoot", {{"max", 50}}}};
  const JobSpec loose = wire::parse_job_spec(doc);
  const TuningOutcome ok = run_tuning(loose, on_threads(2));
  const json r = wire::to_json(ok, loose);
  for (std::size_t s = 0; s < 3; ++s) {
    const json& c = r.at("scenarios").at(s).at("constraints").at("overshoot").at("max");
    const SimulationOutcome alone =
        run_simulation(separate_job(loose, kListed[s], ok.best.controller));
    EXPECT_EQ(c.at("value"), *alone.result.metrics.overshoot_pct);
    EXPECT_LE(*alone.result.metrics.overshoot_pct, 50.0);
    EXPECT_TRUE(r.at("scenarios").at(s).at("feasible").get<bool>());
  }
  EXPECT_TRUE(r.at("feasible").get<bool>());
}

// ------------------------------------------------------------------------------------------
// Bad specs

struct BadSpec {
  std::string name;
  json spec;
  std::string code;
  std::string path;
};

std::vector<BadSpec> bad_specs() {
  const auto with = [](json patch) {
    json s = small_spec(4, 3, 0.05);
    s.merge_patch(patch);
    return s;
  };
  std::vector<json> many(65, json{{"M", 50}});
  return {
      {"unknown_parameter", with({{"scenarios", {{{"Mass", 40}}}}}), "invalid_value",
       "/scenarios/0/Mass"},
      {"negative_mass", with({{"scenarios", {json::object(), {{"M", -1}}}}}), "out_of_range",
       "/scenarios/1/M"},
      {"scenario_not_object", with({{"scenarios", {40}}}), "wrong_type", "/scenarios/0"},
      {"scenarios_not_array", with({{"scenarios", {{"M", 40}}}}), "wrong_type", "/scenarios"},
      {"too_many_scenarios", with({{"scenarios", many}}), "over_limit", "/scenarios"},
      {"pr_above_ps", with({{"scenarios", {{{"Ps", 1e5}, {"Pr", 2e5}}}}}), "invalid_value",
       "/scenarios/0"},
      {"stroke_below_step", with({{"scenarios", {{{"x_s", 0.005}}}}}), "out_of_range",
       "/scenarios/0/x_s"},
      {"inverted_range", with({{"uncertainty", {{"M", {80, 40}}, {"samples", 4}}}}),
       "invalid_value", "/uncertainty/M/1"},
      {"equal_range", with({{"uncertainty", {{"M", {40, 40}}, {"samples", 4}}}}), "invalid_value",
       "/uncertainty/M/1"},
      {"range_not_pair", with({{"uncertainty", {{"M", {40}}, {"samples", 4}}}}), "invalid_value",
       "/uncertainty/M"},
      {"range_unknown", with({{"uncertainty", {{"mass", {40, 80}}, {"samples", 4}}}}),
       "invalid_value", "/uncertainty/mass"},
      {"range_not_physical", with({{"uncertainty", {{"M", {-1, 80}}, {"samples", 4}}}}),
       "out_of_range", "/uncertainty/M/0"},
      {"range_string", with({{"uncertainty", {{"M", {"40", 80}}, {"samples", 4}}}}), "wrong_type",
       "/uncertainty/M/0"},
      {"samples_missing", with({{"uncertainty", {{"M", {40, 80}}}}}), "missing_key",
       "/uncertainty/samples"},
      {"samples_zero", with({{"uncertainty", {{"M", {40, 80}}, {"samples", 0}}}}), "out_of_range",
       "/uncertainty/samples"},
      {"samples_too_many", with({{"uncertainty", {{"M", {40, 80}}, {"samples", 65}}}}),
       "out_of_range", "/uncertainty/samples"},
      {"samples_only", with({{"uncertainty", {{"samples", 4}}}}), "invalid_value", "/uncertainty"},
      {"list_plus_samples_over",
       with({{"scenarios", std::vector<json>(60, json{{"M", 50}})},
             {"uncertainty", {{"M", {40, 80}}, {"samples", 10}}}}),
       "over_limit", "/uncertainty/samples"},
      {"alpha_zero", with({{"objective", {{"aggregate", "cvar"}, {"alpha", 0}}}}), "out_of_range",
       "/objective/alpha"},
      {"alpha_above_one", with({{"objective", {{"aggregate", "cvar"}, {"alpha", 1.5}}}}),
       "out_of_range", "/objective/alpha"},
      {"alpha_missing", with({{"objective", {{"aggregate", "cvar"}}}}), "missing_key",
       "/objective/alpha"},
      {"alpha_without_cvar", with({{"objective", {{"aggregate", "mean"}, {"alpha", 0.5}}}}),
       "invalid_value", "/objective/alpha"},
      {"unknown_aggregate", with({{"objective", {{"aggregate", "median"}}}}), "invalid_value",
       "/objective/aggregate"},
      {"zn_with_scenarios",
       with({{"scenarios", {{{"M", 40}}}}, {"tuner", {{"method", "ziegler_nichols"}}}}),
       "invalid_value", "/scenarios"},
      {"budget_counts_scenarios",
       json{{"tuner", {{"particles", 200}, {"iterations", 100}}},
            {"uncertainty", {{"M", {40, 80}}, {"samples", 64}}}},
       "over_limit", "/tuner/iterations"},
  };
}

TEST(RobustBadSpecs, EachIsAFourHundredNamingThePath) {
  TestServer server;
  auto client = server.client();
  for (const BadSpec& b : bad_specs()) {
    SCOPED_TRACE(b.name);
    // The parser alone...
    try {
      (void)wire::parse_job_spec(b.spec);
      ADD_FAILURE() << "accepted: " << b.spec.dump();
    } catch (const wire::SpecError& e) {
      EXPECT_EQ(e.path(), b.path) << e.what();
      EXPECT_EQ(e.code(), b.code) << e.what();
    }
    // ...and the service.
    const auto r = post_json(client, "/v1/jobs", b.spec.dump());
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 400) << r->body;
    const json error = json::parse(r->body).at("error");
    EXPECT_EQ(error.at("path"), b.path) << r->body;
    EXPECT_EQ(error.at("code"), b.code) << r->body;
  }
  // A number beyond a double inside a scenario names its path too.
  const auto huge = post_json(client, "/v1/jobs", R"({"scenarios": [{"M": 40}, {"M": 1e400}]})");
  ASSERT_TRUE(huge);
  EXPECT_EQ(huge->status, 400);
  EXPECT_EQ(json::parse(huge->body).at("error").at("path"), "/scenarios/1/M") << huge->body;
  // An aggregate without scenarios is fine: one plant.
  const auto fine = post_json(client, "/v1/jobs",
                              json{{"objective", {{"aggregate", "worst"}}},
                                   {"simulation", {{"duration", 0.02}}},
                                   {"tuner", {{"particles", 2}, {"iterations", 1}}}}
                                  .dump());
  ASSERT_TRUE(fine);
  EXPECT_EQ(fine->status, 201) << fine->body;
}

// ------------------------------------------------------------------------------------------
// The real server, killed mid-job

/// About half a second of work on two threads: 8 particles x 40 iterations x 3 plants x 0.5 s.
const json kKillSpec = {{"name", "robust crash test"},
                        {"simulation", {{"duration", 0.5}}},
                        {"scenarios", {{{"M", 40}}}},
                        {"uncertainty", {{"M", {40, 80}}, {"beta", {5e8, 9e8}}, {"samples", 2}}},
                        {"objective", {{"aggregate", "worst"}}},
                        {"tuner", {{"particles", 8}, {"iterations", 40}, {"seed", 9}}}};

json get(httplib::Client& c, const std::string& path) {
  const auto r = c.Get(path.c_str());
  if (!r) {
    ADD_FAILURE() << "GET " << path << ": " << httplib::to_string(r.error());
    return json();
  }
  return json::parse(r->body);
}

json poll(httplib::Client& c, const std::string& id, const std::function<bool(const json&)>& done) {
  const auto deadline = std::chrono::steady_clock::now() + 120s;
  json job;
  do {
    job = get(c, "/v1/jobs/" + id);
    if (done(job)) return job;
    std::this_thread::sleep_for(2ms);
  } while (std::chrono::steady_clock::now() < deadline);
  ADD_FAILURE() << id << " did not get there: " << job.dump();
  return job;
}

TEST(RobustCrashResume, Kill9MidJobResumesBitIdenticalToEhatuneTune) {
  TempDir dir;
  // `ehatune tune` of the spec, one thread: the reference.
  const std::string spec_path = dir.file("spec.json");
  write_bytes(spec_path, kKillSpec.dump());
  EhatuneProcess tune({"tune", spec_path, "--quiet", "--threads", "1"});
  json expected = json::parse(tune.read_all());
  ASSERT_EQ(tune.wait(), 0) << tune.log();
  expected.erase("elapsed_seconds");
  ASSERT_EQ(expected.at("scenarios").size(), 3u);
  ASSERT_EQ(expected.at("aggregate").at("method"), "worst");

  const std::string db = dir.file("jobs.db");
  std::string id;
  std::size_t stopped_at = 0;
  {
    ServeOnDatabase serve(db, {"--threads", "2"});
    ASSERT_GT(serve.port(), 0) << serve.process().seen() << serve.process().log();
    auto client = serve.client();
    id = submit(client, kKillSpec);
    const json job = poll(client, id, [](const json& j) {
      return j.at("progress").at("iteration").get<std::size_t>() >= 5;
    });
    stopped_at = job.at("progress").at("iteration").get<std::size_t>();
    serve.process().kill9();
  }
  ASSERT_LT(stopped_at, 40u) << "the job finished before the kill";
  ServeOnDatabase serve(db, {"--threads", "2"});
  ASSERT_GT(serve.port(), 0) << serve.process().seen() << serve.process().log();
  EXPECT_NE(serve.process().seen().find("resumed 1"), std::string::npos) << serve.process().seen();
  auto client = serve.client();
  const json job = poll(client, id, [](const json& j) { return is_finished(j); });
  ASSERT_EQ(job.at("status"), "succeeded") << job.dump();
  json result = get(client, "/v1/jobs/" + id + "/result");
  result.erase("elapsed_seconds");
  EXPECT_EQ(result.at("scenarios"), expected.at("scenarios"));
  EXPECT_EQ(result.at("cost"), expected.at("cost"));
  EXPECT_EQ(result, expected);
  std::cout << "  killed at iteration " << stopped_at << " of 40\n";
}

}  // namespace
}  // namespace ehatune::test
