// Core speed: RK4 plant steps per second on one core, and PSO evaluations per second for the
// paper job at 1 and 2 threads. Run: ./build/bench/ehatune_bench
// Compare figures as ratios within one run (shared, noisy machines).

#include <benchmark/benchmark.h>

#include "ehatune/core/eha_plant.hpp"
#include "ehatune/core/job.hpp"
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
