#pragma once
/// @file core_documents.hpp
/// Between the engine's values and the documents' plain values (documents.hpp), for the code
/// that links both (CLI, server, tests): the names of the core enums that cross the wire, from
/// the tables of enum_names.hpp (the writers use these), and conversions of read documents to the
/// engine's types (e.g. a Ziegler-Nichols answer of the service into paper_tuning_spec).

#include <optional>
#include <string_view>
#include <vector>

#include "ehatune/core/controller.hpp"
#include "ehatune/core/identification.hpp"
#include "ehatune/core/job.hpp"
#include "ehatune/core/metrics.hpp"
#include "ehatune/core/nelder_mead.hpp"
#include "ehatune/core/polish_state.hpp"
#include "ehatune/core/pso.hpp"
#include "ehatune/core/scenarios.hpp"
#include "ehatune/core/simulator.hpp"
#include "ehatune/core/ziegler_nichols.hpp"
#include "ehatune/wire/documents.hpp"

namespace ehatune::wire {

/// The document's name of a core enumerator, from its table in enum_names.hpp.
[[nodiscard]] std::string_view name(SimStatus value);
[[nodiscard]] std::string_view name(ControllerType value);
[[nodiscard]] std::string_view name(StopReason value);
[[nodiscard]] std::string_view name(TuningMethod value);
[[nodiscard]] std::string_view name(TuningPhase value);
[[nodiscard]] std::string_view name(PolishStep value);
[[nodiscard]] std::string_view name(PolishStop value);
[[nodiscard]] std::string_view name(Aggregate value);
[[nodiscard]] std::string_view name(ScenarioSource value);
[[nodiscard]] std::string_view name(IdentificationMode value);
/// The core enumerator a document names, or nullopt.
[[nodiscard]] std::optional<SimStatus> sim_status_named(std::string_view text);
[[nodiscard]] std::optional<ControllerType> controller_type_named(std::string_view text);
[[nodiscard]] std::optional<StopReason> stop_reason_named(std::string_view text);

[[nodiscard]] SimStatus to_core(doc::SimStatus value);
[[nodiscard]] ControllerType to_core(doc::ControllerType value);
[[nodiscard]] PidGains to_core(const doc::PidGains& gains);
[[nodiscard]] StandardGains to_core(const doc::StandardGains& gains);
[[nodiscard]] SmcParams to_core(const doc::SmcParams& smc);
[[nodiscard]] Metrics to_core(const doc::Metrics& metrics);
[[nodiscard]] std::vector<TracePoint> to_core(const std::vector<doc::TracePoint>& trace);
/// The experiment as the engine reports it (simulations and plant steps included).
[[nodiscard]] ZieglerNicholsResult to_core(const doc::ZieglerNichols& zn);

}  // namespace ehatune::wire
