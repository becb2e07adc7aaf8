#pragma once
/// @file sse.hpp
/// An incremental parser of server-sent events (the `text/event-stream` format of the HTML
/// standard): feed it the bytes as they arrive, in chunks of any size, and it hands out each
/// complete event. Lines end in LF, CRLF or CR; `:` lines are comments (keep-alives); several
/// `data:` lines join with LF; an event is dispatched at the blank line that ends it.

#include <cstddef>
#include <functional>
#include <optional>
#include <string>
#include <string_view>

namespace ehatune::client {

/// One event.
struct SseEvent {
  std::string event = "message";  ///< the `event:` field ("message" when absent)
  std::string data;               ///< the `data:` lines, joined with LF
  std::optional<std::string> id;  ///< the `id:` field, when the event had one
};

class SseParser {
 public:
  using Handler = std::function<bool(const SseEvent&)>;

  /// `on_event` is called for each complete event; returning false stops the parsing (feed then
  /// returns false too).
  explicit SseParser(Handler on_event) : on_event_(std::move(on_event)) {}

  /// Parses the next bytes. Returns false once a handler has returned false or the stream has
  /// exceeded `max_event_bytes` (a broken or hostile stream).
  bool feed(std::string_view bytes);

  /// The last `id:` seen (what a reconnection sends as Last-Event-ID).
  [[nodiscard]] const std::optional<std::string>& last_event_id() const { return last_id_; }

  /// An event larger than this stops the parser.
  static constexpr std::size_t max_event_bytes = std::size_t{16} << 20;

 private:
  bool line(std::string_view text);
  bool dispatch();

  Handler on_event_;
  std::string pending_;   ///< an incomplete line
  bool skip_lf_ = false;  ///< the previous chunk ended in CR: a leading LF belongs to it
  bool stopped_ = false;
  SseEvent current_;
  bool has_data_ = false;
  std::size_t event_bytes_ = 0;
  std::optional<std::string> last_id_;
};

}  // namespace ehatune::client
