#pragma once
// The subcommands, each `int (const Arguments&, std::ostream& out, std::ostream& err)`.

#include <iosfwd>

#include "arguments.hpp"

namespace ehatune::cli {

int paper_command(const std::vector<std::string>& args, std::ostream& out, std::ostream& err);
int simulate_command(const std::vector<std::string>& args, std::ostream& out, std::ostream& err);
int tune_command(const std::vector<std::string>& args, std::ostream& out, std::ostream& err);
int spec_command(const std::vector<std::string>& args, std::ostream& out, std::ostream& err);
int serve_command(const std::vector<std::string>& args, std::ostream& out, std::ostream& err);

// Against the service (remote_commands.cpp).
int submit_command(const std::vector<std::string>& args, std::ostream& out, std::ostream& err);
int wait_command(const std::vector<std::string>& args, std::ostream& out, std::ostream& err);
int status_command(const std::vector<std::string>& args, std::ostream& out, std::ostream& err);
int history_command(const std::vector<std::string>& args, std::ostream& out, std::ostream& err);
int result_command(const std::vector<std::string>& args, std::ostream& out, std::ostream& err);
int cancel_command(const std::vector<std::string>& args, std::ostream& out, std::ostream& err);
int list_command(const std::vector<std::string>& args, std::ostream& out, std::ostream& err);
/// `simulate SPEC.json` on the service (`a` holds its parsed arguments).
int remote_simulate(const Arguments& a, std::ostream& out, std::ostream& err);
/// `paper` through the service (`a` holds its parsed arguments).
int remote_paper(const Arguments& a, std::ostream& out, std::ostream& err);

}  // namespace ehatune::cli
