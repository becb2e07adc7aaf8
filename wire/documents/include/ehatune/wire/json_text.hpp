#pragma once
/// @file json_text.hpp
/// JSON text to a document, for every reader of text from outside (the service's request bodies,
/// the C interface's arguments, spec files): nesting deeper than 64 levels is rejected before it
/// is built; a syntax error throws SpecError "malformed_json" naming the byte, a number beyond
/// a double's range SpecError "invalid_value" naming its JSON pointer. Core-free.

#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

#include "ehatune/wire/spec_error.hpp"

namespace ehatune::wire {

/// `key` as a JSON pointer token (RFC 6901: ~ as ~0, / as ~1).
[[nodiscard]] std::string pointer_token(const std::string& key);

/// Parses JSON text without interpreting it. Throws SpecError.
[[nodiscard]] nlohmann::json parse_json_text(std::string_view text);

}  // namespace ehatune::wire
