// Quality of the paper job (`ehatune tune {}`: 30 particles x 100 iterations, h = 1e-5) over
// several seeds, without and with the Nelder-Mead polish (tuner.polish, docs/model.md "Polish"):
// median and worst final cost, evaluations, wall and CPU time, printed as a table, then each seed.
// Both runs of a seed share the same swarm (the polish starts after it), so the difference is the
// polish alone.
//
// Run: ./build/bench/ehatune_bench_quality [--seeds 10] [--evaluations 300] [--threads 2]

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <stdexcept>
#include <string>
#include <vector>

#include "ehatune/core/job.hpp"
#include "process_cpu.hpp"

namespace {

using namespace ehatune;

struct Run {
  double cost = 0.0;
  std::size_t evaluations = 0;
  double seconds = 0.0;
  double cpu_seconds = 0.0;  ///< CPU time of the process over the run (all threads)
  std::string polish_stop;
  std::size_t polish_evaluations = 0;
  double cost_before = 0.0;
};

using bench::process_cpu_seconds;

Run run(std::uint64_t seed, std::size_t polish, std::size_t threads) {
  JobSpec spec;  // the paper job
  spec.tuner.pso.seed = seed;
  if (polish > 0) {
    NelderMeadSettings s;
    s.evaluations = polish;
    spec.tuner.polish = s;
  }
  TuningControl control;
  control.threads = threads;
  const double cpu = process_cpu_seconds();
  const auto start = std::chrono::steady_clock::now();
  const TuningOutcome out = run_tuning(spec, control);
  Run r;
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  r.cpu_seconds = process_cpu_seconds() - cpu;
  r.cost = out.best.evaluation.cost;
  r.evaluations = out.evaluations;
  if (out.polish) {
    r.polish_stop = std::string(to_string(out.polish->stop));
    r.polish_evaluations = out.polish->evaluations;
    r.cost_before = out.polish->cost_before;
  }
  return r;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 == 1 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

void row(const char* name, const std::vector<Run>& runs) {
  std::vector<double> cost;
  std::vector<double> evals;
  std::vector<double> secs;
  std::vector<double> cpu;
  double total = 0.0;
  for (const Run& r : runs) {
    cost.push_back(r.cost);
    evals.push_back(static_cast<double>(r.evaluations));
    secs.push_back(r.seconds);
    cpu.push_back(r.cpu_seconds);
    total += r.seconds;
  }
  std::printf("%-12s %14.6e %14.6e %14.6e %12.0f %12.3f %12.3f %12.2f\n", name, median(cost),
              *std::max_element(cost.begin(), cost.end()),
              *std::min_element(cost.begin(), cost.end()), median(evals), median(secs), median(cpu),
              total);
}

double load() {
  double l[1] = {0.0};
  return getloadavg(l, 1) == 1 ? l[0] : -1.0;
}

}  // namespace

int main(int argc, char** argv) {
  std::size_t seeds = 10;
  std::size_t evaluations = 300;
  std::size_t threads = 2;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string key = argv[i];
    const auto value = static_cast<std::size_t>(std::stoul(argv[i + 1]));
    if (key == "--seeds") {
      seeds = value;
    } else if (key == "--evaluations") {
      evaluations = value;
    } else if (key == "--threads") {
      threads = value;
    } else {
      std::fprintf(stderr, "unknown option %s\n", key.c_str());
      return 2;
    }
  }
  if (seeds == 0 || evaluations < 3) {
    std::fprintf(stderr, "expected --seeds >= 1 and --evaluations >= 3\n");
    return 2;
  }
  std::printf(
      "paper job (30 particles x 100 iterations, h = 1e-5), seeds 1..%zu, %zu threads; polish: "
      "nelder_mead, %zu evaluations; load average %.2f at start\n",
      seeds, threads, evaluations, load());
  std::vector<Run> plain;
  std::vector<Run> polished;
  for (std::uint64_t seed = 1; seed <= seeds; ++seed) {
    plain.push_back(run(seed, 0, threads));
    polished.push_back(run(seed, evaluations, threads));
    // The polish starts from the same swarm: its cost_before is the unpolished job's cost.
    if (polished.back().cost_before != plain.back().cost) {
      std::fprintf(stderr, "seed %llu: polish started from %.17g, the PSO job ended at %.17g\n",
                   static_cast<unsigned long long>(seed), polished.back().cost_before,
                   plain.back().cost);
      return 1;
    }
  }
  std::printf("\n%-12s %14s %14s %14s %12s %12s %12s %12s\n", "", "median cost", "worst cost",
              "best cost", "median evals", "median s", "median cpu s", "total s");
  row("pso", plain);
  row("pso+polish", polished);
  std::printf("\n%6s %14s %14s %10s %8s %12s\n", "seed", "pso cost", "polished", "gain %", "evals",
              "polish stop");
  for (std::size_t i = 0; i < seeds; ++i) {
    std::printf("%6zu %14.6e %14.6e %10.3f %8zu %12s\n", i + 1, plain[i].cost, polished[i].cost,
                100.0 * (plain[i].cost - polished[i].cost) / plain[i].cost,
                polished[i].polish_evaluations, polished[i].polish_stop.c_str());
  }
  std::printf("\nload average %.2f at the end\n", load());
  return 0;
}
