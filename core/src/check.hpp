#pragma once
// Helpers for programming-error checks: messages carry the actual and the expected value.

#include <sstream>
#include <stdexcept>
#include <string>
#include <string_view>

namespace ehatune::detail {

template <class T>
std::string describe(const T& value) {
  std::ostringstream out;
  out.precision(17);
  out << value;
  return out.str();
}

/// Throws std::invalid_argument("<what> = <actual>, expected <expected>") unless `ok`.
template <class T>
void require(bool ok, std::string_view what, const T& actual, std::string_view expected) {
  if (!ok) {
    throw std::invalid_argument(std::string(what) + " = " + describe(actual) + ", expected " +
                                std::string(expected));
  }
}

}  // namespace ehatune::detail
