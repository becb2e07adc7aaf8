// Core speed: RK4 plant steps per second on one core, scalar and in lanes (every Highway target
// this CPU supports), and PSO evaluations per second for the paper job at 1 and 2 threads.
// Run: ./build/bench/ehatune_bench
// Compare figures as ratios within one run (shared, noisy machines).

#include <benchmark/benchmark.h>

#include "ehatune/core/eha_plant.hpp"
#include "ehatune/core/job.hpp"
#include "ehatune/core/lane_engine.hpp"
#include "ehatune/core/rk4.hpp"
#include "ehatune/core/simulator.hpp"

namespace {

using namespace ehatune;

/// Raw RK4 steps of the nonlinear plant under a held command (the inner loop of every run).
void BM_Rk4PlantStep(benchmark::State& state) {
  const EhaPlant plant{RigParams{}};
  EhaPlant::State x = plant.initial_state();
  const double u = 0.5;
  const auto f = [&](const EhaPlant::State& s) -> EhaPlant::State {
    return plant.derivative(s, u);
  };
  for (auto _ : state) {
    x = rk4_step(x, 1e-5, f);
    benchmark::DoNotOptimize(x);
    if (plant.at_stroke_limit(x)) x = plant.initial_state();
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_Rk4PlantStep);

/// One closed-loop run of the paper scenario (SMC, ZN gains): 50 000 RK4 steps + 500 samples.
void BM_PaperSimulation(benchmark::State& state) {
  const JobSpec spec;
  std::size_t steps = 0;
  for (auto _ : state) {
    const SimulationOutcome out = run_simulation(spec);
    steps += out.result.plant_steps;
    benchmark::DoNotOptimize(out.evaluation.cost);
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(steps));
  state.counters["plant_steps_per_s"] =
      benchmark::Counter(static_cast<double>(steps), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_PaperSimulation)->Unit(benchmark::kMillisecond);

/// The paper scenario's closed loop (SMC, 0.5 s, h = 1e-5) for a group of candidates with
/// spread gains: the same work in lanes and on the scalar path.
struct LaneGroup {
  explicit LaneGroup(std::size_t n) : plant(RigParams{}) {
    const JobSpec spec;
    for (std::size_t i = 0; i < n; ++i) {
      ControllerParams p = controller_params(spec);
      p.gains.kp = 900.0 + 20.0 * static_cast<double>(i);
      p.gains.kd = 3.5 + 0.05 * static_cast<double>(i);
      controllers.emplace_back(p, spec.simulation.control_period);
    }
    for (const Controller& c : controllers) lanes.push_back(LaneCandidate{&plant, &c});
  }
  EhaPlant plant;
  std::vector<Controller> controllers;
  std::vector<LaneCandidate> lanes;
};

/// Lane-steps per second on one core: one group of `lane_group_width()` candidates on the
/// Highway target `range(0)` (an index into lane_targets::available(), best first).
void BM_LaneSteps(benchmark::State& state) {
  const std::vector<std::int64_t> targets = lane_targets::available();
  const auto index = static_cast<std::size_t>(state.range(0));
  if (index >= targets.size()) {
    state.SkipWithError("no such target on this CPU");
    return;
  }
  lane_targets::force(targets[index]);
  const std::size_t width = lane_group_width();
  const LaneGroup group(width);
  const JobSpec spec;
  std::vector<SimResult> out(width);
  std::size_t steps = 0;
  for (auto _ : state) {
    simulate_lanes(group.lanes, spec.reference, spec.simulation, {}, out);
    for (const SimResult& r : out) steps += r.plant_steps;
    benchmark::DoNotOptimize(out.front().metrics.rmse);
  }
  state.SetLabel(lane_targets::name(targets[index]) + ", " + std::to_string(width) + " lanes");
  state.counters["lane_steps_per_s"] =
      benchmark::Counter(static_cast<double>(steps), benchmark::Counter::kIsRate);
  lane_targets::force(0);
}
BENCHMARK(BM_LaneSteps)->DenseRange(0, 4)->Unit(benchmark::kMillisecond);

/// The same closed loops one after the other on the scalar path (EhaPlant::derivative).
void BM_ScalarSteps(benchmark::State& state) {
  const std::size_t width = lane_group_width();
  const LaneGroup group(width);
  const JobSpec spec;
  std::size_t steps = 0;
  for (auto _ : state) {
    for (const LaneCandidate& l : group.lanes) {
      const SimResult r =
          detail::simulate_scalar(*l.plant, *l.controller, spec.reference, spec.simulation);
      steps += r.plant_steps;
      benchmark::DoNotOptimize(r.metrics.rmse);
    }
  }
  state.counters["lane_steps_per_s"] =
      benchmark::Counter(static_cast<double>(steps), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_ScalarSteps)->Unit(benchmark::kMillisecond);

/// PSO iterations of the paper job (30 particles, all candidates of an iteration as one batch),
/// at `range(0)` threads. Items are evaluations.
void BM_PaperPsoEvaluations(benchmark::State& state) {
  JobSpec spec;
  spec.tuner.pso.iterations = 3;
  spec.trace_points = 0;
  TuningControl control;
  control.threads = static_cast<std::size_t>(state.range(0));
  std::size_t evaluations = 0;
  for (auto _ : state) {
    const TuningOutcome out = run_tuning(spec, control);
    evaluations += out.evaluations;
    benchmark::DoNotOptimize(out.best.evaluation.cost);
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(evaluations));
  state.counters["evaluations_per_s"] =
      benchmark::Counter(static_cast<double>(evaluations), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_PaperPsoEvaluations)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
