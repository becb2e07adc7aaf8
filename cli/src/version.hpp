#pragma once
// The version `ehatune --version` prints, configured at build time (cli/cmake/version.cmake).

#include <string_view>

namespace ehatune::cli {

/// "ehatune 0.1.0" (the CMake project version), with " (git 84d9ba7c1e2f)" when built from a git
/// checkout ("-dirty" when it had uncommitted changes).
[[nodiscard]] std::string_view version_text();

}  // namespace ehatune::cli
