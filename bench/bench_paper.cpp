// The paper job (`ehatune tune` with `{}`: 30 particles x 100 iterations, h = 1e-5, 1.5e8 plant
// steps) through ehatune's lane engine at 1 and 2 threads, and beside it pagmo2 (`pso_gen` with
// `thread_bfe`, 30 particles, 100 generations) over the project's own scalar simulation of the
// same spec (detail::simulate_scalar: EhaPlant::derivative and RK4, one candidate per call).
// One process, one machine, so the printed ratios compare like with like.
// Run: ./build/bench/ehatune_bench_paper   (built when pagmo2, libpagmo-dev, is installed)

#include <benchmark/benchmark.h>

#include <chrono>
#include <cstdio>
#include <map>
#include <pagmo/algorithm.hpp>
#include <pagmo/algorithms/pso_gen.hpp>
#include <pagmo/batch_evaluators/thread_bfe.hpp>
#include <pagmo/bfe.hpp>
#include <pagmo/population.hpp>
#include <pagmo/problem.hpp>
#include <string>

#include "ehatune/core/job.hpp"
#include "ehatune/core/lane_engine.hpp"
#include "process_cpu.hpp"

namespace {

using namespace ehatune;

std::map<std::string, double>& seconds() {
  static std::map<std::string, double> s;
  return s;
}

using bench::process_cpu_seconds;

/// `ehatune tune {}`: the paper job through run_tuning, `range(0)` threads.
void BM_PaperJobEhatune(benchmark::State& state) {
  const JobSpec spec;
  TuningControl control;
  control.threads = static_cast<std::size_t>(state.range(0));
  double best = 0.0;
  for (auto _ : state) {
    const double cpu = process_cpu_seconds();
    const auto start = std::chrono::steady_clock::now();
    const TuningOutcome out = run_tuning(spec, control);
    best = out.best.evaluation.cost;
    const std::string key = "ehatune/" + std::to_string(state.range(0));
    seconds()[key] =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    seconds()[key + "/cpu"] = process_cpu_seconds() - cpu;
  }
  state.counters["best_rmse"] = best;
  state.SetLabel(lane_target_name() + ", groups of " + std::to_string(lane_group_width()));
}
BENCHMARK(BM_PaperJobEhatune)
    ->Arg(1)
    ->Arg(2)
    ->Iterations(1)
    ->Unit(benchmark::kSecond)
    ->UseRealTime();

/// The paper job's cost as a pagmo user-defined problem: RMSE of the SMC with (kp, ki, kd) in
/// MODEL.md's box, simulated by the project's scalar path.
struct PaperUdp {
  JobSpec spec{};
  EhaPlant plant{RigParams{}};
  [[nodiscard]] pagmo::vector_double fitness(const pagmo::vector_double& x) const {
    ControllerParams p = controller_params(spec);
    p.gains = PidGains{x[0], x[1], x[2]};
    const SimResult r = detail::simulate_scalar(
        plant, Controller(p, spec.simulation.control_period), spec.reference, spec.simulation);
    return {evaluate_cost(spec.objective, r, spec.simulation.duration).cost};
  }
  [[nodiscard]] std::pair<pagmo::vector_double, pagmo::vector_double> get_bounds() const {
    return {{1.0, 0.0, 0.01}, {3000.0, 1e5, 20.0}};
  }
};

/// pagmo2: pso_gen (100 generations, 20 % velocity clamp) with thread_bfe on all cores; the
/// population of 30 is evaluated by the same bfe (3030 evaluations in all, ehatune's 3001).
void BM_PaperJobPagmo(benchmark::State& state) {
  double best = 0.0;
  for (auto _ : state) {
    const double cpu = process_cpu_seconds();
    const auto start = std::chrono::steady_clock::now();
    const pagmo::problem prob{PaperUdp{}};
    const pagmo::bfe bfe{pagmo::thread_bfe{}};
    pagmo::population pop{prob, bfe, 30u, 1u};
    pagmo::pso_gen uda(100u, 0.7298, 2.05, 2.05, 0.2, 5u, 2u, 4u, false, 1u);
    uda.set_bfe(bfe);
    pagmo::algorithm algo{uda};
    pop = algo.evolve(pop);
    best = pop.champion_f()[0];
    seconds()["pagmo"] =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    seconds()["pagmo/cpu"] = process_cpu_seconds() - cpu;
  }
  state.counters["best_rmse"] = best;
}
BENCHMARK(BM_PaperJobPagmo)->Iterations(1)->Unit(benchmark::kSecond)->UseRealTime();

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  const auto& s = seconds();
  const auto get = [&](const std::string& k) { return s.count(k) ? s.at(k) : 0.0; };
  const double one = get("ehatune/1");
  const double two = get("ehatune/2");
  const double pagmo = get("pagmo");
  std::printf(
      "\nlane target %s; paper job wall time (process CPU time):\n"
      "  ehatune  1 thread  %.3f s (%.3f s)\n"
      "  ehatune  2 threads %.3f s (%.3f s): %.2fx the 1-thread speed\n"
      "  pagmo2   2 threads %.3f s (%.3f s), pso_gen + thread_bfe\n",
      lane_target_name().c_str(), one, get("ehatune/1/cpu"), two, get("ehatune/2/cpu"),
      two > 0.0 ? one / two : 0.0, pagmo, get("pagmo/cpu"));
  if (two > 0.0 && pagmo > 0.0) {
    std::printf("ehatune is %.2fx faster than pagmo2 (%.2fx in CPU time)\n", pagmo / two,
                get("pagmo/cpu") / get("ehatune/2/cpu"));
  }
  return 0;
}
