#pragma once
/// @file pso.hpp
/// Particle swarm optimisation as docs/model.md states it (paper eqs. 19-21):
/// `v = w v + c1 r1 (pbest - x) + c2 r2 (gbest - x)`, `x = x + v`, `r1, r2 ~ U[0, 1)` per
/// dimension, `w(k) = w_max - (w_max - w_min) k / k_max`, velocities clamped to a fraction of each
/// dimension's range, positions clamped to the box.
///
/// Each particle draws from its own stream `Rng(seed, particle)`, only in the serial update, so a
/// run is bit-identical for any thread count. The swarm state can be exported after any iteration
/// and a run restored from it continues bit-identically.

#include <cstddef>
#include <cstdint>
#include <functional>
#include <optional>
#include <string_view>
#include <vector>

#include "ehatune/core/batch_evaluator.hpp"
#include "ehatune/core/cancel_token.hpp"
#include "ehatune/core/polish_state.hpp"
#include "ehatune/core/problem.hpp"
#include "ehatune/core/rng.hpp"

namespace ehatune {

/// Where a candidate stands in Deb's order (docs/model.md "Constraints"): an unevaluated slot
/// (cost +infinity) loses to everything; a successful run beats a failed one; failed runs rank by
/// cost (the failure penalty); successful ones: feasible (violation 0) before infeasible, two
/// feasible by cost, two infeasible by total violation.
struct Standing {
  double cost = 0.0;
  double violation = 0.0;
  SimStatus status = SimStatus::ok;
};
/// True when `candidate` is strictly better than `incumbent` (ties keep the incumbent). Without
/// constraints (violation always 0) this is `candidate.cost < incumbent.cost`.
[[nodiscard]] bool better(const Standing& candidate, const Standing& incumbent);

/// Axis-aligned search box in the optimiser's coordinates.
struct SearchBox {
  std::vector<double> lower;
  std::vector<double> upper;
  [[nodiscard]] std::size_t dimension() const { return lower.size(); }
};
/// Throws std::invalid_argument unless lower/upper have equal non-zero size, are finite and
/// lower < upper in every dimension.
void validate(const SearchBox& box);

struct PsoSettings {
  std::size_t particles = 30;
  std::size_t iterations = 100;
  double w_max = 0.9;
  double w_min = 0.4;
  double c1 = 2.0;
  double c2 = 2.0;
  double velocity_clamp = 0.2;  ///< max |v| as a fraction of each dimension's range
  std::uint64_t seed = 1;
  /// Stall rule, off when 0: stop once gbest improved by no more than
  /// `stall_tolerance * |gbest|` over this many consecutive iterations (a lower violation, or
  /// becoming feasible, always counts as progress).
  std::size_t stall_iterations = 0;
  double stall_tolerance = 0.0;
  /// Wall-clock budget [s], off when 0. Checked between iterations (not deterministic by nature).
  double max_seconds = 0.0;
};
/// Throws std::invalid_argument naming the setting, its value and the expected range.
void validate(const PsoSettings& settings);

/// The whole swarm between two iterations. Vectors of particles x dimension are row-major.
struct SwarmState {
  std::size_t iteration = 0;    ///< iterations completed
  std::size_t evaluations = 0;  ///< candidates evaluated so far
  std::size_t dimension = 0;
  std::vector<double> positions;  ///< where each particle is evaluated next
  std::vector<double> velocities;
  std::vector<double> pbest_positions;
  std::vector<double> pbest_costs;  ///< +infinity before the first evaluation
  std::vector<SimStatus> pbest_status;
  std::vector<double> pbest_violations;  ///< total constraint violation of each pbest (0: none)
  std::vector<double> gbest_position;
  double gbest_cost = 0.0;
  SimStatus gbest_status = SimStatus::ok;
  double gbest_violation = 0.0;
  std::vector<Rng::State> rng;       ///< one stream per particle
  std::size_t last_improvement = 0;  ///< iteration at which the stall rule last saw progress
  double stall_reference_cost = 0.0;
  double stall_reference_violation = 0.0;  ///< gbest violation when the stall rule saw progress
  /// Set once a job's polish (nelder_mead.hpp) has done a step. Then `iteration` and
  /// `evaluations` count the whole job's history entries and candidates (PSO plus polish), as a
  /// checkpoint's reader expects, and `polish->pso_iteration`/`pso_evaluations` the swarm's own;
  /// the swarm itself never reads or writes this (PolishPhase splits it off before a resume).
  std::optional<PolishState> polish;

  [[nodiscard]] std::size_t particles() const { return rng.size(); }
};

/// What an observer receives after each iteration.
struct IterationReport {
  std::size_t iteration = 0;    ///< 1-based
  std::size_t evaluations = 0;  ///< total so far
  std::vector<double> gbest_position;
  double gbest_cost = 0.0;
  SimStatus gbest_status = SimStatus::ok;
  double gbest_violation = 0.0;  ///< total constraint violation of gbest (0: feasible)
  double best_cost = 0.0;        ///< best of this iteration's evaluations
  /// Mean over this iteration's successful evaluations; nullopt when all failed.
  std::optional<double> mean_cost;
  std::size_t failed = 0;       ///< evaluations of this iteration whose simulation failed
  double diversity = 0.0;       ///< mean distance to the centroid, in box-normalised coordinates
  std::size_t plant_steps = 0;  ///< RK4 steps this iteration's evaluations took
  /// Set on every report of a job with a polish (absent otherwise): which phase it comes from.
  std::optional<TuningPhase> phase;
  std::optional<PolishStep> polish_step;  ///< polish reports: what the Nelder-Mead step did
};

enum class StopReason { iterations, stalled, time_budget, cancelled };
[[nodiscard]] std::string_view to_string(StopReason reason);

/// How one run is driven.
struct PsoRunControl {
  std::function<void(const IterationReport&, const SwarmState&)>
      observer;  ///< after each iteration
  CancelToken cancel;
  std::optional<SwarmState> resume;  ///< continue from an exported state
  /// Seconds the resumed swarm already ran before (in earlier processes): they count against
  /// `max_seconds` and in `elapsed_seconds`. Finite and >= 0.
  double elapsed_before = 0.0;
};

struct PsoResult {
  SwarmState state;  ///< final swarm (gbest inside)
  StopReason stop = StopReason::iterations;
  std::vector<IterationReport> history;  ///< the iterations run by this call
  double elapsed_seconds = 0.0;          ///< this call's wall time plus `elapsed_before`
};

class ParticleSwarm {
 public:
  /// `initial` particles (each of box dimension) take the first positions of the first swarm.
  /// Throws std::invalid_argument for invalid settings, box or initial particles.
  ParticleSwarm(PsoSettings settings, SearchBox box, std::vector<std::vector<double>> initial = {});

  [[nodiscard]] const PsoSettings& settings() const { return settings_; }
  [[nodiscard]] const SearchBox& box() const { return box_; }

  /// Fresh swarm: random positions in the box (or the initial particles), random velocities within
  /// the clamp. Nothing evaluated yet.
  [[nodiscard]] SwarmState initial_state() const;

  /// Checks that `state` fits this swarm (sizes, iteration within budget); throws otherwise.
  void check_compatible(const SwarmState& state) const;

  /// One iteration: evaluates all positions as one batch, updates personal and global bests, then
  /// moves the swarm. When `cancel` is raised during the batch, `state` is left unchanged and
  /// nullopt is returned.
  [[nodiscard]] std::optional<IterationReport> iterate(const Problem& problem,
                                                       const BatchEvaluator& evaluator,
                                                       SwarmState& state,
                                                       const CancelToken& cancel = {}) const;

  /// Runs until the iteration budget, the stall rule, the time budget or cancellation.
  [[nodiscard]] PsoResult run(const Problem& problem, const BatchEvaluator& evaluator,
                              const PsoRunControl& control = {}) const;

 private:
  PsoSettings settings_;
  SearchBox box_;
  std::vector<std::vector<double>> initial_;
  std::vector<double> max_velocity_;
};

}  // namespace ehatune
