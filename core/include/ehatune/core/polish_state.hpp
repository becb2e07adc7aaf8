#pragma once
/// @file polish_state.hpp
/// The state of a Nelder-Mead polish between two of its steps (docs/model.md "Polish"), as plain
/// values: what a checkpoint of a job that is polishing keeps inside its swarm state
/// (SwarmState::polish), so that a resumed job ends bit-identical to an uninterrupted one.

#include <cstddef>
#include <string_view>
#include <vector>

#include "ehatune/core/simulator.hpp"

namespace ehatune {

/// Which part of a tuning job produced an iteration report: the swarm, or the polish after it.
enum class TuningPhase { pso, polish };
[[nodiscard]] std::string_view to_string(TuningPhase phase);

/// What one Nelder-Mead step did: built the initial simplex, or replaced the worst vertex by the
/// reflected, expanded or contracted point (inside or outside), or shrank the simplex.
enum class PolishStep { initial, reflect, expand, contract, shrink };
[[nodiscard]] std::string_view to_string(PolishStep step);

/// The simplex after a whole step. Vectors over vertices x dimension are row-major; vertices are
/// kept best first in Deb's order (pso.hpp better()), ties in their earlier order.
struct PolishState {
  std::size_t pso_iteration = 0;    ///< PSO iterations completed before the polish began
  std::size_t pso_evaluations = 0;  ///< candidates the PSO evaluated before the polish began
  std::size_t steps = 0;            ///< Nelder-Mead steps done, the initial simplex being step 1
  std::size_t evaluations = 0;      ///< candidates the polish evaluated (gbest not counted)
  std::size_t dimension = 0;
  std::vector<double> vertices;    ///< (dimension + 1) x dimension, optimiser coordinates
  std::vector<double> costs;       ///< one per vertex
  std::vector<SimStatus> status;   ///< one per vertex
  std::vector<double> violations;  ///< one per vertex: total constraint violation (0: feasible)

  [[nodiscard]] std::size_t vertex_count() const { return costs.size(); }
};

}  // namespace ehatune
