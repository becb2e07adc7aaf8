#pragma once
/// @file command_line.hpp
/// The `ehatune` command line: `ehatune <command> [options]`.

#include <iosfwd>
#include <string>
#include <vector>

namespace ehatune::cli {

/// Exit codes scripts can rely on.
enum ExitCode : int {
  kExitOk = 0,           ///< done
  kExitJobFailed = 1,    ///< the job failed or was cancelled, or a simulation failed
  kExitBadUsage = 2,     ///< bad usage or bad spec
  kExitUnreachable = 3,  ///< the server could not be reached (or could not serve: 429, 5xx)
  /// Ctrl-C while following a job, and the job was left running (detached): 128 + SIGINT, as a
  /// shell reports a command that SIGINT stopped.
  kExitInterrupted = 130
};

/// Runs one command (`args` without the program name). Results go to `out`, progress and
/// errors to `err`.
int run(const std::vector<std::string>& args, std::ostream& out, std::ostream& err);

}  // namespace ehatune::cli
