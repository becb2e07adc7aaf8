// What the durable job store costs per PSO iteration: one transaction with the history entry,
// progress and best, with and without the checkpoint of the swarm (the paper job's 30 x 3, and
// a 200-particle swarm), on a file database in WAL mode with synchronous=FULL (an fsync per
// commit), the service's setting. Compare with an iteration of the paper job (~110 ms on two
// cores): the checkpoint is the small part.

#include <benchmark/benchmark.h>

#include <unistd.h>
#include <cstdlib>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "ehatune/core/job.hpp"
#include "ehatune/server/sqlite_job_store.hpp"
#include "ehatune/wire/job_spec_json.hpp"
#include "ehatune/wire/result_json.hpp"

namespace {

using namespace ehatune;

void BM_RecordIteration(benchmark::State& state) {
  const auto particles = static_cast<std::size_t>(state.range(0));
  const bool checkpoint = state.range(1) != 0;
  std::string dir = std::filesystem::temp_directory_path().string() + "/ehatune_bench_XXXXXX";
  if (!::mkdtemp(dir.data())) {
    state.SkipWithError("mkdtemp");
    return;
  }
  {
    server::SqliteStoreOptions options;
    options.path = dir + "/jobs.db";
    options.checkpoint_every = checkpoint ? 1 : 1'000'000'000;
    auto store = server::open_sqlite_job_store(options);
    JobSpec spec;
    spec.tuner.pso.particles = particles;
    spec.tuner.pso.iterations = 10'000;
    const nlohmann::json normalised = wire::to_json(spec);
    const std::string id =
        store
            ->insert(server::NewJob{"bench", normalised, 10'000, "", normalised.dump(),
                                    std::chrono::system_clock::now()})
            .id;
    store->mark_running(id, std::chrono::system_clock::now());
    SwarmState swarm = make_swarm(spec).initial_state();
    const ParameterMapping mapping(spec.tuner.dimensions);
    IterationReport report;
    report.gbest_position = swarm.positions;
    report.gbest_position.resize(swarm.dimension);
    report.gbest_cost = 0.00174200;
    report.best_cost = 0.0018;
    report.mean_cost = 0.0025;
    server::IterationUpdate update;
    update.best = server::JobBest{
        0.00174200, "ok",
        wire::gains_to_json(mapping.apply(controller_params(spec), report.gbest_position))};
    for (auto _ : state) {
      ++swarm.iteration;
      swarm.evaluations += particles;
      report.iteration = swarm.iteration;
      report.evaluations = swarm.evaluations;
      update.entry = server::make_history_entry(report.iteration, wire::to_json(report, mapping));
      update.progress = server::JobProgress{swarm.iteration, 10'000, swarm.evaluations};
      store->record_iteration(id, update, swarm);
      if (swarm.iteration == 9'999) state.SkipWithError("out of iterations");
    }
  }
  std::filesystem::remove_all(dir);
}
BENCHMARK(BM_RecordIteration)
    ->ArgsProduct({{30, 200}, {0, 1}})
    ->ArgNames({"particles", "checkpoint"})
    ->Unit(benchmark::kMicrosecond)
    ->UseRealTime();

}  // namespace
