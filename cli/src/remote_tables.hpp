#pragma once
// `--output table`: the service's documents as tables for people.

#include <iosfwd>
#include <string>

#include "ehatune/client/types.hpp"

namespace ehatune::cli {

void print_job_table(const client::JobInfo& job, std::ostream& out);
void print_list_table(const client::JobPage& page, std::ostream& out);
void print_history_table(const client::History& history, std::ostream& out);
void print_result_table(const std::string& id, const client::TuningResult& result,
                        std::ostream& out);
void print_simulation_table(const client::SimulationResult& result, std::ostream& out);

}  // namespace ehatune::cli
