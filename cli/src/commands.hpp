#pragma once
// The subcommands, each `int (const Arguments&, std::ostream& out, std::ostream& err)`: the
// arguments CLI11 has already parsed and checked against the command's options
// (command_line.cpp), results on `out`, progress and errors on `err`, the exit code returned.

#include <iosfwd>

#include "arguments.hpp"

namespace ehatune::cli {

int paper_command(const Arguments& a, std::ostream& out, std::ostream& err);
int simulate_command(const Arguments& a, std::ostream& out, std::ostream& err);
int tune_command(const Arguments& a, std::ostream& out, std::ostream& err);
int spec_command(const Arguments& a, std::ostream& out, std::ostream& err);
int serve_command(const Arguments& a, std::ostream& out, std::ostream& err);

// Against the service (remote_commands.cpp).
int submit_command(const Arguments& a, std::ostream& out, std::ostream& err);
int wait_command(const Arguments& a, std::ostream& out, std::ostream& err);
int status_command(const Arguments& a, std::ostream& out, std::ostream& err);
int history_command(const Arguments& a, std::ostream& out, std::ostream& err);
int result_command(const Arguments& a, std::ostream& out, std::ostream& err);
int cancel_command(const Arguments& a, std::ostream& out, std::ostream& err);
int list_command(const Arguments& a, std::ostream& out, std::ostream& err);
/// `simulate SPEC.json` on the service.
int remote_simulate(const Arguments& a, std::ostream& out, std::ostream& err);
/// `paper` through the service.
int remote_paper(const Arguments& a, std::ostream& out, std::ostream& err);

}  // namespace ehatune::cli
