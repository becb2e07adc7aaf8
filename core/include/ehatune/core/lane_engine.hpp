#pragma once
/// @file lane_engine.hpp
/// The lane engine: several closed-loop runs of the nonlinear EHA plant in lockstep, one SIMD
/// lane per candidate (Highway, dynamic dispatch to the widest target of the CPU). The plant's
/// RK4 steps run in the lanes; the controllers, references and metrics at the control instants
/// run per lane in scalar code (1 % of the work).
///
/// Every lane's result is bit-identical to `detail::simulate_scalar` of the same candidate (the
/// scalar path: EhaPlant::derivative and rk4_step), whichever lane, group or CPU target ran it:
/// both compute the same exactly rounded operations in the same order (see EhaPlant).

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "ehatune/core/controller.hpp"
#include "ehatune/core/eha_plant.hpp"
#include "ehatune/core/reference.hpp"
#include "ehatune/core/simulator.hpp"

namespace ehatune {

/// One lane: its plant (its own rig, so a group may mix candidates and scenarios) and its
/// controller. Both must outlive the call.
struct LaneCandidate {
  const EhaPlant* plant = nullptr;
  const Controller* controller = nullptr;
};

/// Most candidates one group of lanes holds (two AVX-512 vectors of doubles); larger batches
/// are run group after group.
inline constexpr std::size_t kMaxLaneGroup = 16;

/// Candidates per group the dispatched target runs best: two vectors' lanes (16 on AVX-512,
/// 8 on AVX2, 4 on SSE4), two independent dependency chains in flight.
[[nodiscard]] std::size_t lane_group_width();

/// Name of the Highway target the engine dispatches to ("AVX3", "AVX2", "SSE4", "EMU128", ...).
[[nodiscard]] std::string lane_target_name();

/// Runs every candidate's closed loop from its plant's initial state, as `simulate` does (same
/// statuses, messages, times reached, plant steps, metrics and, with `options.trace_points`,
/// traces); `out[i]` belongs to `candidates[i]`. The cancel token, checked every control
/// period, stops the whole group. Throws std::invalid_argument for an invalid `config`, a size
/// mismatch or a null pointer.
void simulate_lanes(std::span<const LaneCandidate> candidates, const Reference& reference,
                    const SimConfig& config, const SimOptions& options, std::span<SimResult> out);

/// For tests and benchmarks: the Highway targets compiled into this binary that this CPU
/// supports (HWY_* bits, best first), their names, and a way to force one.
namespace lane_targets {
[[nodiscard]] std::vector<std::int64_t> available();
[[nodiscard]] std::string name(std::int64_t target);
/// Dispatch only to `target` from now on (0: the best supported again). Not safe while other
/// threads simulate.
void force(std::int64_t target);
}  // namespace lane_targets

}  // namespace ehatune
