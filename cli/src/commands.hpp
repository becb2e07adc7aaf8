#pragma once
// The subcommands, each `int (const Arguments&, std::ostream& out, std::ostream& err)`.

#include <iosfwd>

#include "arguments.hpp"

namespace ehatune::cli {

int paper_command(const std::vector<std::string>& args, std::ostream& out, std::ostream& err);
int simulate_command(const std::vector<std::string>& args, std::ostream& out, std::ostream& err);
int tune_command(const std::vector<std::string>& args, std::ostream& out, std::ostream& err);
int spec_command(const std::vector<std::string>& args, std::ostream& out, std::ostream& err);

}  // namespace ehatune::cli
