#pragma once
/// @file nelder_mead.hpp
/// A bounded, deterministic Nelder-Mead polish of a swarm's best (docs/model.md "Polish"), on any
/// Problem, ranking by Deb's rules (pso.hpp better()) so constraints hold as in the swarm.
///
/// With the worst vertex `x_w` and the centroid `c` of the others, a step tries
/// `x_r = c + alpha (c - x_w)` (reflection, alpha = 1) and `x_e = c + gamma (c - x_w)`
/// (expansion, gamma = 2) as one batch; then, when needed, one contraction
/// `x_c = c + rho (x_r - c)` (outside, when x_r beats x_w) or `x_c = c + rho (x_w - c)` (inside),
/// rho = 0.5; and when that fails too, the shrink `x_i = x_1 + sigma (x_i - x_1)`, sigma = 0.5,
/// of every vertex but the best as one batch. Every point is clamped to the box. The initial
/// simplex is the start point and, along each axis d, the start point plus 5 % of the box's range
/// in d (minus, where plus would leave the box: a point on a bound would flatten the simplex).
/// All batches go through the BatchEvaluator, all decisions are made serially on their results,
/// so a polish is bit-identical for any thread count, and resumes bit-identically from the
/// PolishState exported after any step.

#include <cstddef>
#include <functional>
#include <optional>
#include <span>
#include <string_view>
#include <vector>

#include "ehatune/core/batch_evaluator.hpp"
#include "ehatune/core/cancel_token.hpp"
#include "ehatune/core/polish_state.hpp"
#include "ehatune/core/problem.hpp"
#include "ehatune/core/pso.hpp"

namespace ehatune {

struct NelderMeadSettings {
  /// Candidates the polish may evaluate (the start point's known cost not counted). At least the
  /// dimension (the initial simplex). A step starts only while 3 remain (reflection, expansion
  /// and a contraction); a shrink the rest cannot pay for in full moves as many vertices as it
  /// can, best-ranked first.
  std::size_t evaluations = 200;
  double reflection = 1.0;     ///< alpha
  double expansion = 2.0;      ///< gamma
  double contraction = 0.5;    ///< rho
  double shrink = 0.5;         ///< sigma
  double initial_step = 0.05;  ///< initial simplex edge as a fraction of each dimension's range
  /// Converged when the vertices' spread in Deb's ranking quantity (cost when all are feasible,
  /// total violation when all are infeasible) is at most this times |best|. A simplex mixing
  /// feasible and infeasible (or failed) vertices has not converged.
  double spread_tolerance = 1e-12;
};
/// Throws std::invalid_argument naming the setting, its value and the expected range (the
/// budget must cover the `dimension` points of the initial simplex).
void validate(const NelderMeadSettings& settings, std::size_t dimension);

/// Why a polish ended.
enum class PolishStop { evaluations, converged, cancelled };
[[nodiscard]] std::string_view to_string(PolishStop stop);

/// How one polish run is driven.
struct PolishRunControl {
  /// After each step (the initial simplex included). The report's `iteration` is the step count
  /// and `evaluations` the polish's own; gbest_* is the best vertex.
  std::function<void(const IterationReport&, const PolishState&)> observer;
  CancelToken cancel;
  std::optional<PolishState> resume;  ///< continue from an exported state
};

struct PolishResult {
  PolishState state;
  PolishStop stop = PolishStop::evaluations;
  std::vector<IterationReport> history;  ///< the steps run by this call
};

class NelderMead {
 public:
  /// Throws std::invalid_argument for invalid settings or box.
  NelderMead(NelderMeadSettings settings, SearchBox box);

  [[nodiscard]] const NelderMeadSettings& settings() const { return settings_; }
  [[nodiscard]] const SearchBox& box() const { return box_; }

  /// Step 1: the initial simplex around `start` (whose evaluation is already known as
  /// `start_standing`), its `dimension` new points evaluated as one batch. nullopt when cancelled
  /// during the batch.
  [[nodiscard]] std::optional<IterationReport> initial(
      const Problem& problem, const BatchEvaluator& evaluator, std::span<const double> start,
      const Standing& start_standing, PolishState& state, const CancelToken& cancel = {}) const;

  /// Why the polish would stop before its next step (budget or spread rule), nullopt to go on.
  [[nodiscard]] std::optional<PolishStop> finished(const PolishState& state) const;

  /// One step. When `cancel` is raised during a batch, `state` is left unchanged and nullopt is
  /// returned. Throws std::invalid_argument for a state that does not fit (see check_compatible).
  [[nodiscard]] std::optional<IterationReport> step(const Problem& problem,
                                                    const BatchEvaluator& evaluator,
                                                    PolishState& state,
                                                    const CancelToken& cancel = {}) const;

  /// Throws std::invalid_argument unless `state` fits this box (sizes, statuses, budget).
  void check_compatible(const PolishState& state) const;

  /// From `start` (or `control.resume`) until the budget, the spread rule or cancellation.
  [[nodiscard]] PolishResult run(const Problem& problem, const BatchEvaluator& evaluator,
                                 std::span<const double> start, const Standing& start_standing,
                                 const PolishRunControl& control = {}) const;

 private:
  NelderMeadSettings settings_;
  SearchBox box_;
};

/// What a job's result says of its polish.
struct PolishSummary {
  std::size_t budget = 0;
  std::size_t evaluations = 0;
  double cost_before = 0.0;  ///< the swarm's gbest
  double cost_after = 0.0;   ///< the best vertex (the final gains' cost)
  PolishStop stop = PolishStop::evaluations;
};

/// The polish phase of a PSO tuning job (run_tuning), wrapped around ParticleSwarm::run:
///
///     PolishPhase polish(spec.tuner.polish, run);   // before swarm.run(problem, evaluator, run)
///     polish.run(problem, evaluator, swarm.box(), pso);  // after it
///
/// Without settings it changes nothing. With them: every report is marked with its phase; a
/// resumed state whose polish had begun is split into the swarm's own state (which the swarm
/// resumes, finding itself done) and the polish state; after the swarm (unless it was cancelled
/// or never evaluated), the polish runs from gbest, its reports go to the same observer with
/// `iteration`/`evaluations` continuing the swarm's, and the result's state is the checkpoint
/// form (SwarmState::polish).
class PolishPhase {
 public:
  PolishPhase(const std::optional<NelderMeadSettings>& settings, PsoRunControl& run);

  void run(const Problem& problem, const BatchEvaluator& evaluator, const SearchBox& box,
           PsoResult& result);

  /// Set after run() when the polish ran (or resumed).
  [[nodiscard]] const std::optional<PolishSummary>& summary() const { return summary_; }
  /// The final position: the best vertex when Deb's rules prefer it to gbest, else gbest.
  [[nodiscard]] std::span<const double> best_position(const PsoResult& result) const;

 private:
  std::optional<NelderMeadSettings> settings_;
  std::function<void(const IterationReport&, const SwarmState&)> observer_;
  CancelToken cancel_;
  std::optional<PolishState> resume_;
  std::optional<PolishSummary> summary_;
  std::vector<double> best_;
};

/// `swarm` with the polish `state` inside, in the checkpoint form described at SwarmState::polish.
[[nodiscard]] SwarmState with_polish(SwarmState swarm, const PolishState& state);

}  // namespace ehatune
