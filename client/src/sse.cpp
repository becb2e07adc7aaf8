#include "ehatune/client/sse.hpp"

namespace ehatune::client {

bool SseParser::feed(std::string_view bytes) {
  if (stopped_) return false;
  std::size_t start = 0;
  if (skip_lf_ && !bytes.empty()) {
    if (bytes.front() == '\n') start = 1;
    skip_lf_ = false;
  }
  for (std::size_t i = start; i < bytes.size(); ++i) {
    const char ch = bytes[i];
    if (ch != '\n' && ch != '\r') continue;
    // A complete line: what was pending plus bytes[start, i).
    bool go = true;
    if (pending_.empty()) {
      go = line(bytes.substr(start, i - start));
    } else {
      pending_.append(bytes.substr(start, i - start));
      go = line(pending_);
      pending_.clear();
    }
    if (!go) {
      stopped_ = true;
      return false;
    }
    if (ch == '\r') {
      if (i + 1 < bytes.size()) {
        if (bytes[i + 1] == '\n') ++i;
      } else {
        skip_lf_ = true;  // the LF of this CRLF may come in the next chunk
      }
    }
    start = i + 1;
  }
  pending_.append(bytes.substr(start));
  if (pending_.size() + event_bytes_ > max_event_bytes) {
    stopped_ = true;
    return false;
  }
  return true;
}

bool SseParser::line(std::string_view text) {
  if (text.empty()) return dispatch();
  if (text.front() == ':') return true;  // a comment: keep-alive
  std::string_view field = text;
  std::string_view value;
  if (const auto colon = text.find(':'); colon != std::string_view::npos) {
    field = text.substr(0, colon);
    value = text.substr(colon + 1);
    if (!value.empty() && value.front() == ' ') value.remove_prefix(1);
  }
  event_bytes_ += text.size();
  if (event_bytes_ > max_event_bytes) return false;
  if (field == "event") {
    current_.event = std::string(value);
  } else if (field == "data") {
    if (has_data_) current_.data += '\n';
    current_.data.append(value);
    has_data_ = true;
  } else if (field == "id") {
    if (value.find('\0') == std::string_view::npos) {
      current_.id = std::string(value);
      last_id_ = current_.id;
    }
  }
  // "retry" and unknown fields are ignored.
  return true;
}

bool SseParser::dispatch() {
  SseEvent event = std::move(current_);
  const bool had_data = has_data_;
  current_ = SseEvent{};
  has_data_ = false;
  event_bytes_ = 0;
  if (!had_data) return true;  // the standard: an event without data is not dispatched
  return on_event_(event);
}

}  // namespace ehatune::client
