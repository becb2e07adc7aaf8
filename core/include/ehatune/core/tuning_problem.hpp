#pragma once
/// @file tuning_problem.hpp
/// Controller tuning as a Problem: a candidate vector sets some of (kp, ki, kd, lambda, k_s, phi),
/// one closed-loop simulation gives the cost. One evaluation is a pure function of
/// (setup, candidate).

#include <cmath>
#include <cstddef>
#include <optional>
#include <span>
#include <string_view>
#include <type_traits>
#include <vector>

#include "ehatune/core/controller.hpp"
#include "ehatune/core/lane_engine.hpp"
#include "ehatune/core/objective.hpp"
#include "ehatune/core/problem.hpp"
#include "ehatune/core/pso.hpp"
#include "ehatune/core/reference.hpp"
#include "ehatune/core/simulator.hpp"

namespace ehatune {

enum class TunedParameter { kp, ki, kd, lambda, k_s, phi };
[[nodiscard]] std::string_view to_string(TunedParameter parameter);
[[nodiscard]] std::optional<TunedParameter> tuned_parameter_from_string(std::string_view name);

/// One searched dimension. With `log_scale` the optimiser moves in `log10(value)` (bounds > 0).
struct TunedDimension {
  TunedParameter parameter = TunedParameter::kp;
  double lower = 0.0;
  double upper = 1.0;
  bool log_scale = false;
};

/// docs/model.md's default box: kp in [1, 3000], ki in [0, 1e5], kd in [0.01, 20].
[[nodiscard]] std::vector<TunedDimension> default_pid_dimensions();

/// Maps between parameter values and optimiser coordinates.
class ParameterMapping {
 public:
  /// Throws std::invalid_argument for an empty list, a repeated parameter, non-finite or inverted
  /// bounds, or a log-scaled dimension whose lower bound is not positive.
  explicit ParameterMapping(std::vector<TunedDimension> dimensions);

  [[nodiscard]] const std::vector<TunedDimension>& dimensions() const { return dimensions_; }
  [[nodiscard]] std::size_t size() const { return dimensions_.size(); }
  /// The box in optimiser coordinates.
  [[nodiscard]] SearchBox box() const;
  /// `base` with the candidate's parameters set.
  [[nodiscard]] ControllerParams apply(const ControllerParams& base,
                                       std::span<const double> x) const;
  /// Optimiser coordinates of the tuned parameters of `params` (e.g. ZN gains as an initial
  /// particle).
  [[nodiscard]] std::vector<double> coordinates(const ControllerParams& params) const;

 private:
  std::vector<TunedDimension> dimensions_;
};

/// The tuning problem on plant `Plant` (EhaPlant or a test plant).
template <class Plant>
class ControllerTuningProblem final : public Problem {
 public:
  ControllerTuningProblem(Plant plant, ControllerParams base, Reference reference, SimConfig sim,
                          Objective objective, ParameterMapping mapping)
      : plant_(std::move(plant)),
        base_(base),
        reference_(reference),
        sim_(sim),
        objective_(std::move(objective)),
        mapping_(std::move(mapping)) {
    validate(sim_);
  }

  [[nodiscard]] std::size_t dimension() const override { return mapping_.size(); }

  [[nodiscard]] Evaluation evaluate(std::span<const double> x) const override {
    return evaluate_cost(objective_, simulate_candidate(x), sim_.duration);
  }

  /// On EhaPlant: the candidates run in the lane engine, lane_group_width() at a time (the
  /// same bits as evaluate() of each); other plants loop over evaluate().
  void evaluate_batch(std::span<const double> xs, std::span<Evaluation> out,
                      const CancelToken& cancel) const override {
    if constexpr (std::is_same_v<Plant, EhaPlant>) {
      evaluate_lanes(xs, out, cancel);
    } else {
      Problem::evaluate_batch(xs, out, cancel);
    }
  }

  [[nodiscard]] std::size_t preferred_batch() const override {
    if constexpr (std::is_same_v<Plant, EhaPlant>) {
      return lane_group_width();
    } else {
      return 1;
    }
  }

  /// The closed-loop run of one candidate (with a trace when asked).
  [[nodiscard]] SimResult simulate_candidate(std::span<const double> x,
                                             const SimOptions& options = {}) const {
    const ControllerParams params = mapping_.apply(base_, x);
    if (!controller_usable(params)) {
      SimResult bad;
      bad.status = SimStatus::diverged;
      bad.message = "candidate gives an unusable controller (SMC needs kd > 0)";
      return bad;
    }
    return simulate(plant_, Controller(params, sim_.control_period), reference_, sim_, options);
  }

  [[nodiscard]] const ParameterMapping& mapping() const { return mapping_; }
  [[nodiscard]] const ControllerParams& base() const { return base_; }
  [[nodiscard]] const SimConfig& sim() const { return sim_; }
  [[nodiscard]] const Plant& plant() const { return plant_; }
  [[nodiscard]] const Reference& reference() const { return reference_; }
  [[nodiscard]] const Objective& objective() const { return objective_; }

 private:
  /// evaluate() of every candidate, the usable ones in lanes.
  void evaluate_lanes(std::span<const double> xs, std::span<Evaluation> out,
                      const CancelToken& cancel) const {
    const std::size_t d = dimension();
    if (xs.size() != out.size() * d) {
      Problem::evaluate_batch(xs, out, cancel);  // throws with the sizes
      return;
    }
    std::vector<Controller> controllers;
    std::vector<std::size_t> slots;
    controllers.reserve(out.size());
    for (std::size_t i = 0; i < out.size(); ++i) {
      const ControllerParams params = mapping_.apply(base_, xs.subspan(i * d, d));
      if (!controller_usable(params)) {
        out[i] = evaluate(xs.subspan(i * d, d));  // the unusable-controller result
        continue;
      }
      controllers.emplace_back(params, sim_.control_period);
      slots.push_back(i);
    }
    std::vector<LaneCandidate> lanes;
    lanes.reserve(controllers.size());
    for (const Controller& c : controllers) lanes.push_back(LaneCandidate{&plant_, &c});
    std::vector<SimResult> results(lanes.size());
    SimOptions options;
    options.cancel = cancel;
    simulate_lanes(lanes, reference_, sim_, options, results);
    for (std::size_t k = 0; k < slots.size(); ++k) {
      out[slots[k]] = evaluate_cost(objective_, results[k], sim_.duration);
    }
  }

  static bool controller_usable(const ControllerParams& p) {
    return p.type == ControllerType::pid || (p.gains.kd > 0.0 && p.smc.phi > 0.0);
  }

  Plant plant_;
  ControllerParams base_;
  Reference reference_;
  SimConfig sim_;
  Objective objective_;
  ParameterMapping mapping_;
};

}  // namespace ehatune
