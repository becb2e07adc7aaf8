#pragma once
/// @file command_line.hpp
/// The `ehatune` command line: `ehatune <command> [options]`.

#include <iosfwd>
#include <string>
#include <vector>

namespace ehatune::cli {

/// Exit codes scripts can rely on.
enum ExitCode : int {
  kExitOk = 0,          ///< done
  kExitJobFailed = 1,   ///< the job failed or was cancelled, or a simulation failed
  kExitBadUsage = 2,    ///< bad usage or bad spec
  kExitUnreachable = 3  ///< the server could not be reached
};

/// Runs one command (`args` without the program name). Results go to `out`, progress and
/// errors to `err`.
int run(const std::vector<std::string>& args, std::ostream& out, std::ostream& err);

}  // namespace ehatune::cli
