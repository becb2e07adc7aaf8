// JSON text to a document, with a depth limit and errors that name the byte or the path.

#include "ehatune/wire/json_text.hpp"

#include <string>
#include <vector>

#include "ehatune/wire/spec_error.hpp"

namespace ehatune::wire {

using nlohmann::json;

/// `key` as a JSON pointer token (RFC 6901: ~ as ~0, / as ~1).
std::string pointer_token(const std::string& key) {
  std::string out;
  for (char c : key) {
    if (c == '~') {
      out += "~0";
    } else if (c == '/') {
      out += "~1";
    } else {
      out += c;
    }
  }
  return out;
}

namespace {
/// A SpecError whose message starts with its path, as the spec parser's errors do.
[[noreturn]] void fail(const std::string& code, const std::string& path,
                       const std::string& message) {
  throw SpecError(code, path, (path.empty() ? std::string("/") : path) + ": " + message);
}
}  // namespace

namespace {
constexpr int kMaxDepth = 64;

/// The JSON pointer of the value the parser reads next, kept up to date from the parse events, so
/// an error raised while reading a value (a number too large for a double) can name its path.
class PointerTracker {
 public:
  void on_event(json::parse_event_t event, const json& parsed) {
    switch (event) {
      case json::parse_event_t::object_start:
      case json::parse_event_t::array_start:
        enter_value();
        frames_.push_back(Frame{event == json::parse_event_t::array_start, "", -1});
        break;
      case json::parse_event_t::object_end:
      case json::parse_event_t::array_end:
        if (!frames_.empty()) frames_.pop_back();
        break;
      case json::parse_event_t::key:
        if (!frames_.empty() && parsed.is_string()) frames_.back().key = parsed.get<std::string>();
        break;
      case json::parse_event_t::value:
        enter_value();
        break;
    }
  }

  /// Path of the value being read: the current key of an object, the next index of an array.
  [[nodiscard]] std::string next_value_path() const {
    std::string out;
    for (std::size_t i = 0; i < frames_.size(); ++i) {
      const Frame& f = frames_[i];
      // Frames below the top hold the index of the element they are inside; the top one the
      // index of the element about to be read.
      const long index = i + 1 == frames_.size() ? f.index + 1 : f.index;
      out += "/" + (f.array ? std::to_string(index) : pointer_token(f.key));
    }
    return out;
  }

 private:
  struct Frame {
    bool array;
    std::string key;
    long index;  ///< last element started (arrays)
  };
  void enter_value() {
    if (!frames_.empty() && frames_.back().array) ++frames_.back().index;
  }
  std::vector<Frame> frames_;
};
}  // namespace

json parse_json_text(std::string_view text) {
  // Reject deep nesting while parsing, before any of it is built.
  int depth = 0;
  bool too_deep = false;
  PointerTracker pointer;
  const json::parser_callback_t callback = [&](int d, json::parse_event_t event, json& parsed) {
    if (event == json::parse_event_t::object_start || event == json::parse_event_t::array_start) {
      depth = d + 1;
      if (depth > kMaxDepth) too_deep = true;
    }
    if (!too_deep) pointer.on_event(event, parsed);
    return !too_deep;
  };
  json document;
  try {
    document = json::parse(text.begin(), text.end(), callback, /*allow_exceptions=*/true,
                           /*ignore_comments=*/false);
  } catch (const json::parse_error& e) {
    std::string what = e.what();
    if (const auto pos = what.find("] "); pos != std::string::npos) what = what.substr(pos + 2);
    fail("malformed_json", "", "malformed JSON at byte " + std::to_string(e.byte) + ": " + what);
  } catch (const json::out_of_range& e) {
    // A number literal beyond the range of a double (e.g. 1e400): nlohmann refuses it while
    // parsing (out_of_range.406) instead of producing infinity.
    std::string what = e.what();
    if (const auto pos = what.find("] "); pos != std::string::npos) what = what.substr(pos + 2);
    if (!too_deep) {  // past the depth limit the pointer is no longer tracked
      fail("invalid_value", pointer.next_value_path(), "expected a finite number (" + what + ")");
    }
  }
  if (too_deep)
    fail("invalid_value", "", "JSON nested deeper than " + std::to_string(kMaxDepth) + " levels");
  return document;
}

}  // namespace ehatune::wire
