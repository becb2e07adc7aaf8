#pragma once
/// @file paper_experiment.hpp
/// The paper's experiment on the reference rig (docs/model.md "The paper scenario"):
/// Ziegler-Nichols tuning, then PSO tuning of the SMC's PID sliding surface, and Table II's three
/// rows.

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "ehatune/core/job.hpp"

namespace ehatune {

/// The gains the paper publishes for its PSO-tuned SMC (its own rig): kp 1118.2151,
/// ki 7.3e-6, kd 4.0390734.
inline constexpr PidGains kPaperPsoGains{1118.2151, 7.3e-6, 4.0390734};

struct PaperOptions {
  std::size_t threads = 0;  ///< 0: all hardware threads
  std::uint64_t seed = 1;
  /// Seed the first swarm with the ZN gains (warm start), as a lab would.
  bool warm_start = true;
  std::function<void(const IterationReport&)> on_iteration;
};

/// One row of Table II.
struct PaperRow {
  std::string name;  ///< "PID+ZN", "SMC+ZN", "SMC+PSO", "SMC+paper PSO gains"
  SimulationOutcome outcome;
};

struct PaperResult {
  JobSpec spec;  ///< the PSO job that was run
  ZieglerNicholsResult zn;
  TuningOutcome pso;
  /// PID+ZN, SMC+ZN, SMC+PSO, then the paper's published PSO gains on this rig for reference.
  std::vector<PaperRow> rows;
};

/// The paper scenario as a job spec: `JobSpec{}` with the given seed (and ZN warm start).
[[nodiscard]] JobSpec paper_job_spec(std::uint64_t seed = 1);

/// The PSO job after ZN: `spec` with the ZN PID gains (parallel form) as the controller gains
/// and, with `warm_start`, as the first swarm's seed particle. Unchanged gains when ZN failed.
[[nodiscard]] JobSpec paper_tuning_spec(JobSpec spec, const ZieglerNicholsResult& zn,
                                        bool warm_start);

[[nodiscard]] PaperResult run_paper_experiment(const PaperOptions& options = {});

}  // namespace ehatune
