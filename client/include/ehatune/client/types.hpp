#pragma once
/// @file types.hpp
/// The service's JSON documents (README.md "HTTP API") as the client hands them out: the plain
/// values of the wire layer's core-free part (ehatune/wire/documents.hpp, target
/// ehatune::wire_documents), named here in the client's namespace. No engine type appears in
/// them, so a lab tool builds with nlohmann-json and cpp-httplib only. Each value keeps the
/// server's document in `raw`, so nothing the server sends is lost.
///
/// The readers throw ProtocolError (wire::doc::DocumentError) when a document is not what the
/// API describes; the Client turns that into a ClientError of kind `protocol`.

#include <cstddef>
#include <optional>
#include <string>

#include "ehatune/wire/documents.hpp"

namespace ehatune::client {

/// A server document that does not have the shape the API describes. `path` is a JSON pointer.
using ProtocolError = wire::doc::DocumentError;

using wire::doc::is_finished;
using wire::doc::job_state_from_string;
using wire::doc::to_string;
using JobState = wire::doc::JobState;
using SimStatus = wire::doc::SimStatus;
using ControllerType = wire::doc::ControllerType;
using Phase = wire::doc::Phase;
using PolishStep = wire::doc::PolishStep;
using PolishStop = wire::doc::PolishStop;
using AggregateMethod = wire::doc::AggregateMethod;
using ScenarioSource = wire::doc::ScenarioSource;
using IdentificationMode = wire::doc::IdentificationMode;
using Bound = wire::doc::Bound;

using JobProgressInfo = wire::doc::JobProgressInfo;
using JobInfo = wire::doc::JobInfo;
using JobPage = wire::doc::JobPage;
using ErrorInfo = wire::doc::ErrorInfo;
using PidGains = wire::doc::PidGains;
using StandardGains = wire::doc::StandardGains;
using SmcParams = wire::doc::SmcParams;
using ControllerGains = wire::doc::ControllerGains;
using Metrics = wire::doc::Metrics;
using TracePoint = wire::doc::TracePoint;
using IterationProgress = wire::doc::IterationProgress;
using History = wire::doc::History;
using ConstraintResult = wire::doc::ConstraintResult;
using Recheck = wire::doc::Recheck;
using Aggregate = wire::doc::Aggregate;
using ScenarioResult = wire::doc::ScenarioResult;
using Polish = wire::doc::Polish;
using FittedParameter = wire::doc::FittedParameter;
using Identification = wire::doc::Identification;
using ZieglerNicholsRow = wire::doc::ZieglerNicholsRow;
using ZieglerNichols = wire::doc::ZieglerNichols;
using SimulationResult = wire::doc::SimulationResult;
using TuningResult = wire::doc::TuningResult;

/// Filters of `GET /v1/jobs`.
struct ListQuery {
  std::optional<JobState> status;
  std::size_t limit = 20;             ///< 1-100
  std::optional<std::string> cursor;  ///< a job id from a previous page's `next`
};

// The readers (throw ProtocolError).
using wire::doc::constraints_from_json;
using wire::doc::error_from_json;
using wire::doc::gains_from_json;
using wire::doc::history_from_json;
using wire::doc::iteration_from_json;
using wire::doc::job_info_from_json;
using wire::doc::job_page_from_json;
using wire::doc::metrics_from_json;
using wire::doc::sim_status_from_json;
using wire::doc::simulation_from_json;
using wire::doc::tuning_result_from_json;
using wire::doc::ziegler_nichols_from_json;

}  // namespace ehatune::client
