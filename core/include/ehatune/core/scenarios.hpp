#pragma once
/// @file scenarios.hpp
/// Robust tuning's plant scenarios as immutable values (docs/model.md "Scenarios"): a list of
/// overrides of the rig parameters, and/or `S` samples of uncertainty ranges drawn once per job by
/// a seeded Latin hypercube; the aggregates of the scenario costs (mean, worst, CVaR).

#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "ehatune/core/objective.hpp"
#include "ehatune/core/rig_params.hpp"
#include "ehatune/core/simulator.hpp"

namespace ehatune {

[[nodiscard]] std::string_view to_string(Aggregate aggregate);
/// Parses an aggregate name as written by to_string(); nullopt when unknown.
[[nodiscard]] std::optional<Aggregate> aggregate_from_string(std::string_view name);

/// One rig parameter by the name the job spec's `plant` gives it.
struct RigParameter {
  std::string_view name;
  double RigParams::*member;
};
/// Every parameter of RigParams, in declaration order (the canonical order of overrides).
[[nodiscard]] std::span<const RigParameter> rig_parameters();
/// The parameter named `name`, or nullptr.
[[nodiscard]] const RigParameter* find_rig_parameter(std::string_view name);

/// `parameter = value` for one rig parameter.
struct RigOverride {
  std::string parameter;  ///< a name of rig_parameters()
  double value = 0.0;     ///< SI units of that parameter
  friend bool operator==(const RigOverride&, const RigOverride&) = default;
};

/// One listed scenario of a job spec: overrides of the nominal rig and, optionally, of the SMC's
/// nominal model (otherwise the controller keeps the nominal rig's: it does not know which plant
/// it meets).
struct PlantOverrides {
  std::vector<RigOverride> rig;  ///< canonical order, each parameter at most once
  std::optional<NominalModel> nominal;
};

/// `parameter` uniform over `[lower, upper]` (lower < upper).
struct UncertainParameter {
  std::string parameter;  ///< a name of rig_parameters()
  double lower = 0.0;
  double upper = 0.0;
};

/// The spec's `uncertainty`: ranges (canonical order) and the sample count `S` (0: none).
struct Uncertainty {
  std::vector<UncertainParameter> ranges;
  std::size_t samples = 0;
};

/// Stream of the job's Rng that draws the Latin hypercube (the particles use streams 0 .. N-1).
inline constexpr std::uint64_t kScenarioStream = 0x5CE7A210ULL << 32;

/// The Latin hypercube: `samples` points, one value per range. Per parameter (in range order) a
/// permutation `pi` of the S strata (Fisher-Yates, `j = floor(u (i + 1))` for i = S-1 .. 1) then S
/// uniforms `u_k`; point `k` takes `lower + (upper - lower) (pi(k) + u_k) / S`. Drawn from
/// `Rng(seed, kScenarioStream)`. Throws std::invalid_argument for an inverted or non-finite range.
[[nodiscard]] std::vector<std::vector<double>> latin_hypercube(
    std::span<const UncertainParameter> ranges, std::size_t samples, std::uint64_t seed);

enum class ScenarioSource { list, uncertainty };
[[nodiscard]] std::string_view to_string(ScenarioSource source);

/// One plant the tuner meets: the rig with its overrides applied and the controller's nominal
/// model.
struct Scenario {
  std::size_t index = 0;  ///< position in the job's scenario list
  ScenarioSource source = ScenarioSource::list;
  std::vector<RigOverride> overrides;  ///< relative to the nominal rig, canonical order
  RigParams rig{};                     ///< the nominal rig with `overrides` applied
  NominalModel nominal{};              ///< what the SMC uses on this plant
  bool nominal_given = false;          ///< `nominal` overridden by the listed scenario
};

/// The scenario list: `listed` in order, then the Latin hypercube samples of `uncertainty`
/// (drawn with `seed`). `base` is the nominal rig, `base_nominal` the SMC's model on it. Each
/// rig is validated (throws std::invalid_argument naming the scenario and the parameter).
[[nodiscard]] std::vector<Scenario> make_scenarios(const RigParams& base,
                                                   const NominalModel& base_nominal,
                                                   std::span<const PlantOverrides> listed,
                                                   const Uncertainty& uncertainty,
                                                   std::uint64_t seed);

/// The aggregate of scenario costs `c_1 .. c_S` (docs/model.md "Scenarios"): `mean` (summed in
/// scenario order, divided by S), `worst = max`, `cvar`: the mean of the `k = ceil(alpha S)`
/// largest (the k largest summed largest first, divided by k; `alpha S` within 1e-12 relative
/// of an integer counts as that integer). Throws std::invalid_argument for no costs or an alpha
/// outside (0, 1].
[[nodiscard]] double aggregate_costs(std::span<const double> costs, Aggregate aggregate,
                                     double alpha);
/// k of the CVaR: `ceil(alpha S)` within [1, S].
[[nodiscard]] std::size_t cvar_count(std::size_t scenarios, double alpha);

/// The final gains on one scenario.
struct ScenarioOutcome {
  Scenario scenario;
  SimResult result;  ///< no trace
  Evaluation evaluation;
  std::vector<ConstraintCheck> constraints;
  [[nodiscard]] bool feasible() const {
    return evaluation.status == SimStatus::ok && evaluation.violation == 0.0;
  }
};

/// What a robust job reports for its final gains.
struct RobustOutcome {
  Aggregate aggregate = Aggregate::mean;
  double alpha = 1.0;  ///< the CVaR level (cvar only)
  double cost = 0.0;   ///< aggregate_costs() of the scenario costs
  std::vector<ScenarioOutcome> scenarios;
  [[nodiscard]] bool feasible() const {
    for (const ScenarioOutcome& s : scenarios)
      if (!s.feasible()) return false;
    return true;
  }
};

}  // namespace ehatune
