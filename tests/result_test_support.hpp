#pragma once
// Comparing tuning results: everything is deterministic but the wall-clock time it took.

#include <nlohmann/json.hpp>

namespace ehatune::test {

/// A result document (what `ehatune tune` prints) without `elapsed_seconds`.
inline nlohmann::json without_elapsed(nlohmann::json result) {
  result.erase("elapsed_seconds");
  return result;
}

}  // namespace ehatune::test
