#include "ehatune/core/lane_engine.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <optional>

#include "check.hpp"
#include "lane_kernel.hpp"

namespace ehatune {

using detail::get_state;
using detail::LaneBlock;
using detail::put_coefficients;
using detail::put_state;
using detail::require;

std::size_t lane_group_width() {
  return std::min<std::size_t>(kMaxLaneGroup, 2 * detail::lane_vector_width());
}

std::string lane_target_name() {
  return detail::dispatched_lane_target();
}

namespace lane_targets {
std::vector<std::int64_t> available() {
  return detail::compiled_lane_targets();
}
std::string name(std::int64_t target) {
  return detail::lane_target_label(target);
}
void force(std::int64_t target) {
  detail::set_lane_target(target);
}
}  // namespace lane_targets

namespace detail {

void put_coefficients(LaneBlock& b, std::size_t i, const EhaPlant::Coefficients& c) {
  b.coef[kCoPs][i] = c.Ps;
  b.coef[kCoPr][i] = c.Pr;
  b.coef[kCoKv][i] = c.K_v;
  b.coef[kCoCi][i] = c.C_i;
  b.coef[kCoCe][i] = c.C_e;
  b.coef[kCoA][i] = c.A;
  b.coef[kCoXs][i] = c.x_s;
  b.coef[kCoVline][i] = c.V_line;
  b.coef[kCoBeta][i] = c.beta;
  b.coef[kCoB][i] = c.B;
  b.coef[kCoKs][i] = c.K_s;
  b.coef[kCoWnSq][i] = c.w_n_sq;
  b.coef[kCoTwoZetaWn][i] = c.two_zeta_wn;
  b.coef[kCoInvM][i] = c.inv_M;
  b.coef[kCoDeltaSq][i] = c.delta_sq;
}

void put_state(LaneBlock& b, std::size_t i, const EhaPlant::State& x) {
  for (std::size_t r = 0; r < 6; ++r) b.x[r][i] = x[static_cast<Eigen::Index>(r)];
}

EhaPlant::State get_state(const LaneBlock& b, std::size_t i) {
  EhaPlant::State x;
  for (std::size_t r = 0; r < 6; ++r) x[static_cast<Eigen::Index>(r)] = b.x[r][i];
  return x;
}

}  // namespace detail

namespace {

/// One group of at most LaneBlock::kCapacity candidates: detail::simulate_scalar's loop, per
/// lane at the control instants, in lanes between them.
void simulate_group(std::span<const LaneCandidate> lanes, const Reference& reference,
                    const SimConfig& config, const SimOptions& options, std::span<SimResult> out) {
  const std::size_t n = lanes.size();
  const std::size_t n_samples = sample_count(config);
  const std::size_t n_sub = steps_per_period(config);
  const double tc = config.control_period;
  const double h = config.step;
  const std::size_t stride = trace_stride(n_samples, options.trace_points);

  LaneBlock b;
  b.lanes = n;
  b.steps = n_sub;
  b.h = h;
  b.friction = false;
  std::array<ControllerState, LaneBlock::kCapacity> cstate{};
  std::array<std::optional<MetricsAccumulator>, LaneBlock::kCapacity> metrics;
  std::array<bool, LaneBlock::kCapacity> running{};
  for (std::size_t i = 0; i < LaneBlock::kCapacity; ++i) {
    // Padding lanes repeat lane 0, inert from the start.
    const EhaPlant& plant = *lanes[i < n ? i : 0].plant;
    b.plants[i] = &plant;
    put_coefficients(b, i, plant.coefficients());
    const EhaPlant::State x0 = plant.initial_state();
    put_state(b, i, x0);
    b.u[i] = 0.0;
    b.ended[i] = i < n ? 0.0 : 1.0;
    if (i >= n) continue;
    b.friction = b.friction || plant.rig().has_friction();
    running[i] = true;
    out[i] = SimResult{};
    metrics[i].emplace(tc, n_samples, detail::step_shape(reference, EhaPlant::position(x0)));
    if (options.trace_points > 0) out[i].trace.reserve(n_samples / stride + 1);
  }

  const auto fail = [&](std::size_t i, SimStatus status, std::string message, double t) {
    out[i].status = status;
    out[i].message = std::move(message);
    out[i].time_reached = t;
    running[i] = false;
    // Inert from now on, on a finite state (no NaN arithmetic in a dead lane).
    b.ended[i] = 1.0;
    put_state(b, i, b.plants[i]->initial_state());
    b.u[i] = 0.0;
  };

  for (std::size_t k = 0; k < n_samples; ++k) {
    const double t = static_cast<double>(k) * tc;
    const bool cancelled = options.cancel && options.cancel->cancelled();
    const ReferenceSample ref = sample(reference, t);
    bool any = false;
    for (std::size_t i = 0; i < n; ++i) {
      if (!running[i]) continue;
      if (cancelled) {
        fail(i, SimStatus::cancelled, "cancelled", t);
        continue;
      }
      const EhaPlant::State x = get_state(b, i);
      if (!x.allFinite()) {
        fail(i, SimStatus::diverged,
             "state became non-finite before t = " + std::to_string(t) + " s", t);
        continue;
      }
      const EhaPlant& plant = *b.plants[i];
      const double y = EhaPlant::position(x);
      const double v = EhaPlant::velocity(x);
      const double a = plant.acceleration(x);
      const ControllerInput in{ref.r - y, ref.r1 - v, ref.r2 - a, ref.r3, v, a};
      const ControlOutput u = lanes[i].controller->step(in, cstate[i]);
      metrics[i]->add(t, y, in.e, u.u, std::abs(u.u_unsat) >= lanes[i].controller->params().u_max);
      if (options.trace_points > 0 && k % stride == 0) {
        out[i].trace.push_back(TracePoint{t, ref.r, y, u.u, in.e});
      }
      b.u[i] = u.u;
      any = true;
    }
    if (!any) break;

    detail::advance_lanes(b);

    for (std::size_t i = 0; i < n; ++i) {
      if (!running[i]) continue;
      if (b.ended[i] == 0.0) {
        out[i].plant_steps += n_sub;
        out[i].time_reached = t + tc;
        continue;
      }
      const auto j = static_cast<std::size_t>(b.ended[i]);  // 1-based step that stopped it
      out[i].plant_steps += j;
      const double t_hit = t + static_cast<double>(j) * h;
      const double xp = b.x[EhaPlant::kXp][i];
      if (!std::isfinite(xp)) {
        fail(i, SimStatus::diverged,
             "piston position became non-finite at t = " + std::to_string(t_hit) + " s", t_hit);
      } else {
        fail(i, SimStatus::stroke_limit,
             "piston reached the end stop (|x_p| = " + std::to_string(std::abs(xp)) +
                 " m) at t = " + std::to_string(t_hit) + " s",
             t_hit);
      }
    }
  }
  for (std::size_t i = 0; i < n; ++i) out[i].metrics = metrics[i]->finish();
}

}  // namespace

void simulate_lanes(std::span<const LaneCandidate> candidates, const Reference& reference,
                    const SimConfig& config, const SimOptions& options, std::span<SimResult> out) {
  validate(config);
  require(out.size() == candidates.size(), "lane result count", out.size(),
          detail::describe(candidates.size()) + " (one per candidate)");
  for (std::size_t i = 0; i < candidates.size(); ++i) {
    const LaneCandidate& c = candidates[i];
    require(c.plant != nullptr && c.controller != nullptr, "lane candidate " + std::to_string(i),
            "a null plant or controller", "both set");
  }
  for (std::size_t first = 0; first < candidates.size(); first += LaneBlock::kCapacity) {
    const std::size_t count = std::min(LaneBlock::kCapacity, candidates.size() - first);
    simulate_group(candidates.subspan(first, count), reference, config, options,
                   out.subspan(first, count));
  }
}

template <>
SimResult simulate<EhaPlant>(const EhaPlant& plant, const Controller& controller,
                             const Reference& reference, const SimConfig& config,
                             const SimOptions& options) {
  const LaneCandidate one{&plant, &controller};
  SimResult result;
  simulate_lanes(std::span(&one, 1), reference, config, options, std::span(&result, 1));
  return result;
}

}  // namespace ehatune
