// Plant identification (issue 11; MODEL.md "Identification"): the replay against the closed-loop
// simulator bit for bit, the lane replay against the scalar one, recovery of known parameters
// (M = 63.7 kg, B = 3170 N s/m, beta = 6.1e8 Pa: values used nowhere else) from data the project
// simulates itself, open and closed loop, noise-free and with 1 % seeded noise; determinism over
// thread counts and export/resume; the spec's keys and data errors (parser and a real server's
// 400); the CLI's --data CSV and submit --plant-from against a real server. About 20 s.

#include <gtest/gtest.h>

#include <cmath>
#include <cstddef>
#include <cstdio>
#include <functional>
#include <nlohmann/json.hpp>
#include <random>
#include <string>
#include <vector>

#include "bitwise_equality.hpp"
#include "cli_test_support.hpp"
#include "ehatune/core/identification.hpp"
#include "ehatune/core/job.hpp"
#include "ehatune/wire/job_spec_json.hpp"
#include "ehatune/wire/result_json.hpp"
#include "ehatune/wire/spec_error.hpp"
#include "ehatune/wire/swarm_state_json.hpp"
#include "serve_process.hpp"
#include "server_test_support.hpp"
#include "store_test_support.hpp"

#ifndef EHATUNE_BINARY
#error "EHATUNE_BINARY must name the ehatune executable"
#endif

namespace {

using namespace ehatune;
using nlohmann::json;

/// The rig the data come from.
RigParams true_rig() {
  RigParams r;
  r.M = 63.7;
  r.B = 3170.0;
  r.beta = 6.1e8;
  return r;
}

/// A closed-loop step experiment on `rig` with the spec's controller: every control sample.
SimResult experiment(const JobSpec& spec, const RigParams& rig) {
  JobSpec s = spec;
  s.plant.rig = rig;
  s.trace_points = sample_count(s.simulation);
  const EhaPlant plant(rig);
  SimOptions o;
  o.trace_points = s.trace_points;
  return simulate(plant, Controller(controller_params(spec), s.simulation.control_period),
                  s.reference, s.simulation, o);
}

/// The experiment's samples as data: (t, u, x_p) open loop, (t, x_r, x_p) closed loop, with
/// relative noise of `noise` times the largest |x_p| (seeded).
MeasuredData data_of(const SimResult& r, IdentificationMode mode, double noise, unsigned seed) {
  MeasuredData d;
  d.mode = mode;
  double peak = 0.0;
  for (const TracePoint& p : r.trace) peak = std::max(peak, std::abs(p.x_p));
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> gauss(0.0, 1.0);
  for (const TracePoint& p : r.trace) {
    d.t.push_back(p.t);
    d.input.push_back(mode == IdentificationMode::open_loop ? p.u : p.x_r);
    d.x_p.push_back(p.x_p + (noise > 0.0 ? noise * peak * gauss(rng) : 0.0));
  }
  return d;
}

/// The spec whose controller ran the experiment (a PID that stays off the rails: in saturation
/// the response shows the valve's rate, not the mass or the oil), the nominal plant as the guess.
JobSpec base_spec() {
  JobSpec s;
  s.simulation.duration = 0.3;
  s.controller.type = ControllerType::pid;
  s.controller.gains = PidGains{500.0, 6.8e4, 3.876};
  s.tuner.method = TuningMethod::identify;
  s.tuner.pso.particles = 24;
  s.tuner.pso.iterations = 60;
  s.tuner.identify = {
      {"M", 30.0, 120.0, false}, {"B", 1000.0, 12000.0, true}, {"beta", 2e8, 3e9, true}};
  return s;
}

const SimResult& the_experiment() {
  static const SimResult r = experiment(base_spec(), true_rig());
  return r;
}

TuningOutcome identify(JobSpec spec, std::size_t threads,
                       const std::optional<SwarmState>& resume = std::nullopt) {
  TuningControl control;
  control.threads = threads;
  control.resume = resume;
  return run_tuning(spec, control);
}

void expect_recovered(const TuningOutcome& out, double tolerance) {
  ASSERT_TRUE(out.identification);
  const IdentificationOutcome& id = *out.identification;
  ASSERT_EQ(id.values.size(), 3U);
  EXPECT_NEAR(id.values[0], 63.7, tolerance * 63.7) << "M";
  EXPECT_NEAR(id.values[1], 3170.0, tolerance * 3170.0) << "B";
  EXPECT_NEAR(id.values[2], 6.1e8, tolerance * 6.1e8) << "beta";
  EXPECT_EQ(id.rig.M, id.values[0]);
  EXPECT_EQ(id.rig.B, id.values[1]);
  EXPECT_EQ(id.rig.beta, id.values[2]);
  EXPECT_EQ(out.best.result.status, SimStatus::ok);
  EXPECT_EQ(out.best.evaluation.cost, id.fit_rmse);
}

// =============================================================================================
// The replay

TEST(Replay, ClosedLoopReplayOfAStepIsTheSimulatorsRunBitForBit) {
  const JobSpec spec = base_spec();
  const SimResult& r = the_experiment();
  ASSERT_EQ(r.status, SimStatus::ok);
  const MeasuredData d = data_of(r, IdentificationMode::closed_loop, 0.0, 1);
  const ReplayData data = make_replay_data(d, spec.simulation.control_period);
  const Controller controller(controller_params(spec), spec.simulation.control_period);
  const EhaPlant plant(true_rig());
  const ReplaySetup setup{&data, spec.simulation, &controller, std::nullopt, true};
  const EhaPlant* one = &plant;
  ReplayResult lanes;
  replay_lanes(std::span(&one, 1), setup, std::span(&lanes, 1));
  const ReplayResult scalar = detail::replay_scalar(plant, setup);
  ASSERT_EQ(lanes.simulated.size(), r.trace.size());
  for (std::size_t i = 0; i < r.trace.size(); ++i) {
    ASSERT_TRUE(test::same_bits(lanes.simulated[i], r.trace[i].x_p)) << i;
    ASSERT_TRUE(test::same_bits(lanes.command[i], r.trace[i].u)) << i;
  }
  EXPECT_TRUE(test::same_bits(scalar.simulated, lanes.simulated));
  EXPECT_EQ(lanes.metrics.rmse, 0.0);
  EXPECT_EQ(scalar.metrics.rmse, 0.0);
  EXPECT_EQ(lanes.plant_steps, (r.trace.size() - 1) * steps_per_period(spec.simulation));
}

TEST(Replay, OpenLoopLanesOfMixedRigsMatchTheScalarPathAndStopAtTheEndStop) {
  const SimResult& r = the_experiment();
  MeasuredData d = data_of(r, IdentificationMode::open_loop, 0.0, 1);
  // Sparse samples (every third control instant) starting late: the command is 0 before t_0.
  MeasuredData sparse;
  sparse.mode = d.mode;
  for (std::size_t i = 20; i < d.size(); i += 3) {
    sparse.t.push_back(d.t[i]);
    sparse.input.push_back(d.input[i] * 4.0);
    sparse.x_p.push_back(d.x_p[i]);
  }
  const SimConfig timing = base_spec().simulation;
  const ReplayData data = make_replay_data(sparse, timing.control_period);
  std::vector<EhaPlant> plants;
  for (int k = 0; k < 5; ++k) {
    RigParams rig = true_rig();
    rig.M = 40.0 + 10.0 * k;
    rig.F_c = k == 2 ? 150.0 : 0.0;      // one lane with friction
    rig.x_s = k == 4 ? 0.004 : rig.x_s;  // one lane reaches its end stop
    plants.emplace_back(rig);
  }
  std::vector<const EhaPlant*> lanes;
  for (const EhaPlant& p : plants) lanes.push_back(&p);
  const ReplaySetup setup{&data, timing, nullptr, std::nullopt, true};
  std::vector<ReplayResult> out(lanes.size());
  replay_lanes(lanes, setup, out);
  for (std::size_t i = 0; i < lanes.size(); ++i) {
    const ReplayResult one = detail::replay_scalar(plants[i], setup);
    EXPECT_EQ(out[i].status, one.status) << i;
    EXPECT_EQ(out[i].message, one.message) << i;
    EXPECT_EQ(out[i].plant_steps, one.plant_steps) << i;
    EXPECT_TRUE(test::same_bits(out[i].time_reached, one.time_reached)) << i;
    EXPECT_TRUE(test::same_bits(out[i].simulated, one.simulated)) << i;
    EXPECT_TRUE(test::same_bits(out[i].metrics.rmse, one.metrics.rmse)) << i;
  }
  EXPECT_EQ(out[0].status, SimStatus::ok);
  EXPECT_EQ(out[4].status, SimStatus::stroke_limit);
  EXPECT_LT(out[4].simulated.size(), data.instants.size());
  // Before t_0 nothing moved: the first sample of a rig at rest is 0.
  EXPECT_EQ(out[0].simulated.front(), 0.0);
}

TEST(Replay, DataOffTheGridOrOutOfOrderAreProgrammingErrors) {
  MeasuredData d;
  for (int i = 0; i < 10; ++i) {
    d.t.push_back(1e-3 * i);
    d.input.push_back(0.0);
    d.x_p.push_back(0.0);
  }
  EXPECT_NO_THROW((void)control_instants(d, 1e-3));
  MeasuredData off = d;
  off.t[5] = 5.5e-3;
  EXPECT_THROW((void)control_instants(off, 1e-3), std::invalid_argument);
  MeasuredData back = d;
  back.t[5] = back.t[4];
  EXPECT_THROW((void)control_instants(back, 1e-3), std::invalid_argument);
  MeasuredData few = d;
  few.t.pop_back();
  few.input.pop_back();
  few.x_p.pop_back();
  EXPECT_THROW((void)control_instants(few, 1e-3), std::invalid_argument);
}

// =============================================================================================
// Recovery

TEST(Identify, RecoversOpenLoopWithin1PercentNoiseFreeAnd5PercentWith1PercentNoise) {
  JobSpec spec = base_spec();
  spec.data = data_of(the_experiment(), IdentificationMode::open_loop, 0.0, 1);
  const TuningOutcome clean = identify(spec, 2);
  expect_recovered(clean, 0.01);
  EXPECT_LT(clean.identification->fit_rmse, 1e-6);
  spec.data = data_of(the_experiment(), IdentificationMode::open_loop, 0.01, 7);
  expect_recovered(identify(spec, 2), 0.05);
}

TEST(Identify, RecoversClosedLoopWithin1PercentNoiseFreeAnd5PercentWith1PercentNoise) {
  JobSpec spec = base_spec();
  spec.data = data_of(the_experiment(), IdentificationMode::closed_loop, 0.0, 1);
  expect_recovered(identify(spec, 2), 0.01);
  spec.data = data_of(the_experiment(), IdentificationMode::closed_loop, 0.01, 11);
  expect_recovered(identify(spec, 2), 0.05);
}

TEST(Identify, BitIdenticalOverThreadCountsAndThroughAJsonCheckpoint) {
  JobSpec spec = base_spec();
  spec.tuner.pso.particles = 10;
  spec.tuner.pso.iterations = 6;
  spec.data = data_of(the_experiment(), IdentificationMode::closed_loop, 0.01, 3);
  const TuningOutcome one = identify(spec, 1);
  for (std::size_t threads : {2U, 8U}) {
    const TuningOutcome other = identify(spec, threads);
    test::expect_same_state(*one.swarm, *other.swarm);
    test::expect_same_history(one.history, other.history);
    json a = wire::to_json(one, spec);
    json b = wire::to_json(other, spec);
    a.erase("elapsed_seconds");
    b.erase("elapsed_seconds");
    EXPECT_EQ(a, b) << threads << " threads";
  }
  // Export after iteration 2 as JSON text, resume in a fresh run on another thread count.
  std::string checkpoint;
  TuningControl first;
  first.threads = 2;
  first.on_iteration = [&](const IterationReport& r, const SwarmState& st) {
    if (r.iteration == 2) checkpoint = wire::to_json(st).dump();
  };
  (void)run_tuning(spec, first);
  ASSERT_FALSE(checkpoint.empty());
  const TuningOutcome rest =
      identify(spec, 1, wire::swarm_state_from_json(wire::parse_json_text(checkpoint)));
  test::expect_same_state(*one.swarm, *rest.swarm);
  ASSERT_EQ(rest.history.size(), 4U);
  for (std::size_t i = 0; i < 4; ++i) test::expect_same_report(one.history[2 + i], rest.history[i]);
  EXPECT_TRUE(test::same_bits(one.identification->values, rest.identification->values));
  EXPECT_TRUE(test::same_bits(one.identification->fit_rmse, rest.identification->fit_rmse));
}

TEST(Identify, PolishRefinesTheFitBitIdenticallyOverThreadCounts) {
  JobSpec spec = base_spec();
  spec.tuner.pso.particles = 10;
  spec.tuner.pso.iterations = 8;
  spec.tuner.polish = NelderMeadSettings{};
  spec.tuner.polish->evaluations = 40;
  spec.data = data_of(the_experiment(), IdentificationMode::open_loop, 0.0, 1);
  const TuningOutcome one = identify(spec, 1);
  const TuningOutcome two = identify(spec, 2);
  ASSERT_TRUE(one.polish);
  EXPECT_LE(one.polish->cost_after, one.polish->cost_before);
  EXPECT_EQ(one.best.evaluation.cost, one.polish->cost_after);
  EXPECT_TRUE(test::same_bits(one.identification->values, two.identification->values));
  test::expect_same_history(one.history, two.history);
  const json r = wire::to_json(one, spec);
  EXPECT_EQ(r["polish"]["cost_after"].get<double>(), r["identification"]["fit_rmse"].get<double>());
  EXPECT_EQ(r["history"].back()["phase"], "polish");
  EXPECT_TRUE(r["history"].back()["gbest"].contains("M"));

  // Exported during the polish (its third step), resumed: the same fit, bit for bit.
  std::string checkpoint;
  TuningControl first;
  first.threads = 2;
  first.on_iteration = [&](const IterationReport& report, const SwarmState& st) {
    if (report.iteration == 11) checkpoint = wire::to_json(st).dump();
  };
  (void)run_tuning(spec, first);
  ASSERT_FALSE(checkpoint.empty());
  const TuningOutcome rest =
      identify(spec, 1, wire::swarm_state_from_json(wire::parse_json_text(checkpoint)));
  EXPECT_TRUE(test::same_bits(one.identification->values, rest.identification->values));
  EXPECT_TRUE(test::same_bits(one.identification->fit_rmse, rest.identification->fit_rmse));
}

// =============================================================================================
// The spec and the result

/// A spec document with the experiment's data in `mode`.
json spec_document(IdentificationMode mode, double noise = 0.0) {
  json spec = wire::to_json(base_spec());
  const MeasuredData d = data_of(the_experiment(), mode, noise, 5);
  spec["data"] = json{
      {"t", d.t}, {mode == IdentificationMode::open_loop ? "u" : "x_r", d.input}, {"x_p", d.x_p}};
  spec["tuner"]["particles"] = 8;
  spec["tuner"]["iterations"] = 4;
  return spec;
}

std::string error_path(const json& spec) {
  try {
    (void)wire::parse_job_spec(spec);
  } catch (const wire::SpecError& e) {
    return e.path() + " " + e.what();
  }
  return "(accepted)";
}

TEST(IdentifySpec, RoundTripsAndThePaperJobHasNoneOfIt) {
  const json doc = spec_document(IdentificationMode::closed_loop);
  const JobSpec s = wire::parse_job_spec(doc);
  EXPECT_EQ(s.tuner.method, TuningMethod::identify);
  ASSERT_EQ(s.tuner.identify.size(), 3U);
  EXPECT_EQ(s.tuner.identify[0].name, "beta");  // RigParams order: beta, M, B
  EXPECT_TRUE(s.tuner.identify[0].log_scale);
  EXPECT_EQ(s.tuner.identify[1].name, "M");
  EXPECT_FALSE(s.tuner.identify[1].log_scale);  // 30..120 spans less than a decade
  ASSERT_TRUE(s.data);
  EXPECT_EQ(s.data->mode, IdentificationMode::closed_loop);
  EXPECT_EQ(wire::to_json(wire::parse_job_spec(wire::to_json(s))), wire::to_json(s));
  EXPECT_EQ(wire::to_json(s)["data"], doc["data"]);
  const json paper = wire::to_json(JobSpec{});
  EXPECT_FALSE(paper.contains("data"));
  EXPECT_FALSE(paper["tuner"].contains("identify"));
}

TEST(IdentifySpec, BadDataAndBoxesNameTheirPath) {
  const json good = spec_document(IdentificationMode::open_loop);
  const auto with = [&](const std::function<void(json&)>& change) {
    json j = good;
    change(j);
    return error_path(j);
  };
  EXPECT_EQ(with([](json& j) { j["data"]["t"][17] = j["data"]["t"][16]; }).rfind("/data/t/17 ", 0),
            0U);
  EXPECT_NE(with([](json& j) { j["data"]["t"][17] = 0.0165; }).find("/data/t/17: not on the"),
            std::string::npos);
  EXPECT_NE(with([](json& j) { j["data"]["t"][3] = 0.5; }).find("/data/t/4: not increasing"),
            std::string::npos);
  EXPECT_NE(with([](json& j) {
              j["data"]["x_p"].erase(0);
            }).find("/data/x_p: length 299, expected 300 (as /data/t)"),
            std::string::npos);
  EXPECT_EQ(with([](json& j) { j["data"]["x_r"] = j["data"]["u"]; }).rfind("/data/x_r ", 0), 0U);
  EXPECT_EQ(with([](json& j) { j["data"].erase("u"); }).rfind("/data/u ", 0), 0U);
  EXPECT_EQ(with([](json& j) { j["data"]["t"][2] = "x"; }).rfind("/data/t/2 ", 0), 0U);
  EXPECT_EQ(with([](json& j) { j["data"]["t"][0] = -1e-3; }).rfind("/data/t/0 ", 0), 0U);
  EXPECT_EQ(with([](json& j) {
              j["data"] = json{{"t", {0.0, 1e-3}}, {"u", {0.0, 0.0}}, {"x_p", {0.0, 0.0}}};
            }).rfind("/data/t ", 0),
            0U);
  EXPECT_EQ(with([](json& j) { j["data"]["t"] = json::array(); }).rfind("/data/t ", 0), 0U);
  EXPECT_EQ(with([](json& j) {
              j["data"]["t"] = std::vector<double>(1'000'001, 0.0);
            }).rfind("/data/t ", 0),
            0U);
  EXPECT_EQ(with([](json& j) {
              j["tuner"]["identify"]["mass"] = {1, 2};
            }).rfind("/tuner/identify/mass ", 0),
            0U);
  EXPECT_EQ(with([](json& j) {
              j["tuner"]["identify"]["u_max"] = {1, 2};
            }).rfind("/tuner/identify/u_max ", 0),
            0U);
  EXPECT_EQ(with([](json& j) {
              j["tuner"]["identify"]["M"] = {80, 30};
            }).rfind("/tuner/identify/M/1 ", 0),
            0U);
  EXPECT_EQ(with([](json& j) {
              j["tuner"]["identify"]["M"] = {0, 30};
            }).rfind("/tuner/identify/M/0 ", 0),
            0U);
  EXPECT_EQ(
      with([](json& j) { j["tuner"]["identify"] = json::object(); }).rfind("/tuner/identify ", 0),
      0U);
  EXPECT_EQ(with([](json& j) { j.erase("data"); }).rfind("/data ", 0), 0U);
  EXPECT_EQ(with([](json& j) { j["tuner"]["method"] = "pso"; }).rfind("/tuner/identify ", 0), 0U);
  EXPECT_EQ(with([](json& j) {
              j["tuner"]["method"] = "pso";
              j["tuner"].erase("identify");
            }).rfind("/data ", 0),
            0U);
}

TEST(IdentifyResult, CarriesTheFitAndAPlantATuningJobTakes) {
  const JobSpec spec = wire::parse_job_spec(spec_document(IdentificationMode::open_loop));
  const TuningOutcome out = identify(spec, 2);
  const json r = wire::to_json(out, spec);
  EXPECT_EQ(r["method"], "identify");
  const json& id = r["identification"];
  EXPECT_EQ(id["mode"], "open_loop");
  EXPECT_EQ(id["samples"], spec.data->size());
  EXPECT_EQ(id["fit_rmse"].get<double>(), r["cost"].get<double>());
  EXPECT_EQ(id["parameters"]["M"].get<double>(), out.identification->rig.M);
  const json& res = id["residual"];
  ASSERT_EQ(res["t"].size(), spec.data->size());  // 300 samples, within trace_points 500
  double sum_sq = 0.0;
  for (std::size_t i = 0; i < res["t"].size(); ++i) {
    const double e = res["residual"][i].get<double>();
    EXPECT_EQ(e, res["x_p_simulated"][i].get<double>() - res["x_p_measured"][i].get<double>());
    sum_sq += e * e;
  }
  EXPECT_NEAR(std::sqrt(sum_sq / static_cast<double>(res["t"].size())),
              id["fit_rmse"].get<double>(), 1e-12);
  // The history names the fitted parameters; the gains are the job's own.
  EXPECT_TRUE(r["history"].back()["gbest"].contains("beta"));
  EXPECT_EQ(r["gains"]["kp"].get<double>(), 500.0);
  // The plant is the spec's with the fitted values, and a tuning job takes it as it is.
  json tuning = json::object();
  tuning["plant"] = r["plant"];
  const JobSpec t = wire::parse_job_spec(tuning);
  EXPECT_EQ(t.plant.rig.M, out.identification->rig.M);
  EXPECT_EQ(t.plant.rig.beta, out.identification->rig.beta);
  EXPECT_EQ(t.plant.rig.K_v, spec.plant.rig.K_v);
}

// =============================================================================================
// Through the service and the command line

class IdentifyCli : public test::CliFixture {
 protected:
  test::RunResult run(const std::string& args) const {
    const auto out = dir_ / "stdout.txt";
    const auto err = dir_ / "stderr.txt";
    return test::run_shell(test::quote(EHATUNE_BINARY) + " " + args + " >" +
                               test::quote(out.string()) + " 2>" + test::quote(err.string()) +
                               " </dev/null",
                           out, err);
  }
  /// The experiment's open-loop data as CSV text (17 significant digits: exact doubles).
  static std::string csv(const MeasuredData& d) {
    std::string text = "t,u,x_p\n";
    char line[128];
    for (std::size_t i = 0; i < d.size(); ++i) {
      std::snprintf(line, sizeof line, "%.17g,%.17g,%.17g\n", d.t[i], d.input[i], d.x_p[i]);
      text += line;
    }
    return text;
  }
};

TEST_F(IdentifyCli, TuneWithDataCsvRoundTripsItsSamplesAndNamesABadLine) {
  json spec = spec_document(IdentificationMode::open_loop);
  spec.erase("data");
  const MeasuredData d = data_of(the_experiment(), IdentificationMode::open_loop, 0.0, 1);
  const std::string spec_file = write("identify.json", spec.dump());
  const test::RunResult r = run("tune " + test::quote(spec_file) + " --data " +
                                test::quote(write("d.csv", csv(d))) + " --quiet --threads 2");
  ASSERT_EQ(r.exit_code, test::kOk) << r.err;
  const json result = test::stdout_json(r);
  EXPECT_EQ(result["spec"]["data"]["t"].get<std::vector<double>>(), d.t);
  EXPECT_EQ(result["spec"]["data"]["u"].get<std::vector<double>>(), d.input);
  EXPECT_EQ(result["spec"]["data"]["x_p"].get<std::vector<double>>(), d.x_p);
  EXPECT_EQ(result["identification"]["samples"], d.size());

  std::string bad = csv(d);
  bad.replace(bad.find("\n", bad.find("\n", bad.find("\n") + 1) + 1) + 1, 1, "x");  // line 4
  const test::RunResult b = run("tune " + test::quote(spec_file) + " --data " +
                                test::quote(write("bad.csv", bad)) + " --quiet");
  EXPECT_EQ(b.exit_code, test::kBadUsage);
  EXPECT_NE(b.err.find("bad.csv:4: t = "), std::string::npos) << b.err;
  const test::RunResult h = run("tune " + test::quote(spec_file) + " --data " +
                                test::quote(write("h.csv", "t,u,x_r\n0,0,0\n")) + " --quiet");
  EXPECT_EQ(h.exit_code, test::kBadUsage);
  EXPECT_NE(h.err.find("h.csv:1: both u and x_r"), std::string::npos) << h.err;
}

TEST_F(IdentifyCli, TheServiceAnswers400ForBadDataAndPlantFromCopiesTheFittedPlant) {
  test::TestServer server;
  httplib::Client http = server.client();
  json bad = spec_document(IdentificationMode::closed_loop);
  bad["data"]["t"][17] = bad["data"]["t"][16];
  const auto r400 = test::post_json(http, "/v1/jobs", bad.dump());
  ASSERT_TRUE(r400);
  EXPECT_EQ(r400->status, 400);
  EXPECT_EQ(json::parse(r400->body)["error"]["path"], "/data/t/17");

  // An identification job through `ehatune submit --data`, then a tuning job on its plant.
  json spec = spec_document(IdentificationMode::open_loop);
  spec.erase("data");
  const MeasuredData d = data_of(the_experiment(), IdentificationMode::open_loop, 0.0, 1);
  const std::string url = " --url " + server.base_url();
  const test::RunResult fit =
      run("submit " + test::quote(write("identify.json", spec.dump())) + " --data " +
          test::quote(write("d.csv", csv(d))) + " --wait --quiet --output json" + url);
  ASSERT_EQ(fit.exit_code, test::kOk) << fit.err;
  const std::string id = test::stdout_json(fit)["id"].get<std::string>();
  const json fitted = test::get_json(http, "/v1/jobs/" + id + "/result");
  ASSERT_TRUE(fitted.contains("plant")) << fitted.dump().substr(0, 400);
  EXPECT_EQ(fitted["history"].size(), 4U);

  const std::string tuning =
      write("tune.json", R"({"simulation": {"duration": 0.05}, "tuner": {"particles": 4, )"
                         R"("iterations": 2}})");
  const test::RunResult next =
      run("submit " + test::quote(tuning) + " --plant-from " + id + " --output json" + url);
  ASSERT_EQ(next.exit_code, test::kOk) << next.err;
  const std::string next_id = test::stdout_json(next)["id"].get<std::string>();
  const json job = test::get_json(http, "/v1/jobs/" + next_id);
  EXPECT_EQ(job["spec"]["plant"], fitted["plant"]) << job.dump().substr(0, 400);
  test::wait_until_finished(http, next_id);

  // A job without a fitted plant: exit 2 with the reason.
  const test::RunResult none =
      run("submit " + test::quote(tuning) + " --plant-from " + next_id + " --output json" + url);
  EXPECT_EQ(none.exit_code, test::kBadUsage);
  EXPECT_NE(none.err.find("no fitted plant"), std::string::npos) << none.err;
}

// The real server on a database, killed with SIGKILL during an identification job: restarted, it
// resumes from its last checkpoint and ends with the result `ehatune tune` prints, bit for bit.
TEST(IdentifyServer, Kill9DuringTheFitResumesBitIdentically) {
  JobSpec longer = base_spec();
  longer.simulation.duration = 1.0;
  longer.tuner.pso.particles = 16;
  longer.tuner.pso.iterations = 40;
  longer.data = data_of(experiment(longer, true_rig()), IdentificationMode::closed_loop, 0.01, 9);
  const json spec = wire::to_json(longer);
  test::TempDir dir;
  const std::string spec_path = dir.file("spec.json");
  test::write_bytes(spec_path, spec.dump());
  test::EhatuneProcess tune({"tune", spec_path, "--quiet", "--threads", "1"});
  const std::string out = tune.read_all();
  ASSERT_EQ(tune.wait(), 0) << tune.log();
  json expected = json::parse(out);
  expected.erase("elapsed_seconds");

  const std::string db = dir.file("jobs.db");
  std::string id;
  json seen;
  {
    test::ServeOnDatabase serve(db, {"--threads", "2"});
    ASSERT_GT(serve.port(), 0) << serve.process().seen() << serve.process().log();
    auto client = serve.client();
    id = test::submit(client, spec);
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
    do {
      seen = test::get_json(client, "/v1/jobs/" + id);
      if (seen.at("progress").at("iteration").get<std::size_t>() >= 5) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    } while (std::chrono::steady_clock::now() < deadline);
    serve.process().kill9();
  }
  ASSERT_EQ(seen.at("status"), "running") << seen.dump().substr(0, 400);
  EXPECT_EQ(seen.at("progress").at("iterations"), 40);
  EXPECT_TRUE(seen.at("best").at("gains").contains("kp"));  // the job's own gains

  test::ServeOnDatabase serve(db, {"--threads", "2"});
  ASSERT_GT(serve.port(), 0) << serve.process().seen() << serve.process().log();
  EXPECT_NE(serve.process().seen().find("resumed 1"), std::string::npos) << serve.process().seen();
  auto client = serve.client();
  const json job = test::wait_until_finished(client, id);
  ASSERT_EQ(job.at("status"), "succeeded") << job.dump().substr(0, 400);
  json result = test::get_json(client, "/v1/jobs/" + id + "/result");
  result.erase("elapsed_seconds");
  EXPECT_EQ(result.at("identification"), expected.at("identification"));
  EXPECT_EQ(result.at("history"), expected.at("history"));
  EXPECT_EQ(result, expected);
}

}  // namespace
