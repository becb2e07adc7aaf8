#pragma once
// Robust tuning's parts of the job spec and the result (scenarios, uncertainty,
// objective.aggregate/alpha; the result's aggregate and scenarios), called from
// job_spec_json.cpp and result_json.cpp.

#include <nlohmann/json.hpp>

#include "ehatune/core/job.hpp"
#include "json_reader.hpp"

namespace ehatune::wire::detail {

/// `objective.aggregate` and `objective.alpha` (before the objective's finish()).
void read_aggregate(ObjectReader& objective, Objective& out);
/// The top-level `scenarios` and `uncertainty` (before the root's finish()).
void read_scenarios(ObjectReader& root, JobSpec& spec, const JobLimits& limits);
/// Rules across fields: method pso, the scenario count limit, every scenario's rig physical and
/// the reference within its stroke (after check_consistency).
void check_scenarios(const JobSpec& spec, const JobLimits& limits);
/// Adds `scenarios`, `uncertainty` and the objective's `aggregate`/`alpha` to a normalised spec
/// when the job has scenarios (or a non-default aggregate); `{}` stays as it was.
void write_scenarios(const JobSpec& spec, nlohmann::json& document);
/// The result's `aggregate` and `scenarios`; `cost` becomes the aggregate.
void write_robust(const RobustOutcome& robust, nlohmann::json& result);

}  // namespace ehatune::wire::detail
