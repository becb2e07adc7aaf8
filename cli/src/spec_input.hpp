#pragma once
// Reading a job spec from a file or standard input.

#include <string>

#include "ehatune/core/job.hpp"

namespace ehatune::cli {

/// Reads the whole file (`-` for standard input). Throws UsageError when it cannot be read.
[[nodiscard]] std::string read_text(const std::string& path);

/// Reads and parses a spec (throws wire::SpecError or UsageError).
[[nodiscard]] JobSpec read_spec(const std::string& path);

}  // namespace ehatune::cli
