#pragma once
// One HTTP connection as cpp-httplib's Stream: a socket (plain or TLS) with a read buffer, the
// header and I/O deadlines of the request being read, and an answer's header block held back to
// go out with its first body bytes.

#include <sys/types.h>

#include <array>
#include <chrono>
#include <cstddef>
#include <optional>
#include <string>
#include <string_view>

// After Eigen (through the core headers): <resolv.h>, which httplib.h includes, defines `_res`.
#include <httplib.h>
#include <openssl/ssl.h>

namespace ehatune::server::detail {

using SteadyClock = std::chrono::steady_clock;

/// poll()'s timeout for a duration: whole milliseconds, clamped to [0, one day].
[[nodiscard]] int to_poll_ms(SteadyClock::duration d);

/// One connection, plain or TLS, with a read buffer (cpp-httplib reads request lines a byte at
/// a time). Reads wait in poll() on the socket and on the server's wake-up descriptor, only
/// when a read finds nothing there yet. An answer's header block is held back and sent with
/// the first body bytes (one segment per small answer instead of two); anything held is sent
/// before the next read, when an event stream asks whether the peer still reads, and at the end
/// of each request. The peer's and the local address are looked up once per connection.
///
/// A plain connection between requests is filled without waiting (fill()) by the connection
/// poller, which hands it to a thread once a request's head is in (head_ready()).
class ConnectionStream final : public httplib::Stream {
 public:
  ConnectionStream(int fd, SSL* ssl, int wake_fd, std::chrono::milliseconds io_timeout);

  bool is_readable() const override;
  /// The peer still reads: writable within io_timeout and not hung up (an event stream asks
  /// this between events to notice a follower that left).
  bool is_writable() const override;
  ssize_t read(char* ptr, size_t size) override;
  ssize_t write(const char* ptr, size_t size) override;
  void get_remote_ip_and_port(std::string& ip, int& port) const override;
  void get_local_ip_and_port(std::string& ip, int& port) const override;
  socket_t socket() const override { return fd_; }

  /// Sends what write() held back; false when the connection cannot take it.
  bool flush();
  /// The 408 answer of a request whose headers did not arrive in time.
  void answer_timeout(const std::string& answer);
  /// Sends all of it, waiting (poll, up to io_timeout at a time) only while the socket's send
  /// buffer is full.
  ssize_t write_all(const char* ptr, size_t size);
  /// Sends `first` then `second` in one system call where the socket takes them (plain only).
  bool write_both(std::string_view first, std::string_view second);

  /// Waits up to `idle` for the next request's first byte; false on idle timeout, hang-up or
  /// wake-up.
  bool wait_for_request(std::chrono::milliseconds idle);

  /// What one recv() without waiting brought (plain sockets only).
  enum class Fill {
    data,     ///< bytes were appended to the buffer
    nothing,  ///< none there yet (or the buffer is full)
    closed,   ///< the peer closed or the connection failed
  };
  /// Appends what the socket has now to the buffer, never waiting.
  Fill fill();
  /// A request's line and headers are buffered whole (up to their empty line), or the buffer
  /// is full (cpp-httplib then answers a head too long for it).
  [[nodiscard]] bool head_ready() const;
  /// The buffered request head, up to and including its empty line (empty unless head_ready()).
  [[nodiscard]] std::string_view head() const;
  /// Bytes buffered after the head: the start of its body (or of the next request).
  [[nodiscard]] std::size_t buffered_after_head() const;
  /// Bytes read but not yet consumed.
  [[nodiscard]] std::size_t buffered_bytes() const { return len_ - off_; }

  /// A request starts: its line and headers must be in by `deadline`.
  void begin_request(SteadyClock::time_point deadline);
  /// The headers are in: body reads are limited by io_timeout only.
  void end_headers();
  /// The request line and headers parsed (else cpp-httplib answered 400 or 414, and what follows
  /// on the connection cannot be trusted to start a request).
  [[nodiscard]] bool parsed() const { return parsed_; }

  [[nodiscard]] bool header_timed_out() const { return timed_out_; }
  [[nodiscard]] bool wrote() const { return wrote_; }
  [[nodiscard]] bool got_bytes() const { return got_bytes_; }

 private:
  [[nodiscard]] bool buffered() const;
  /// Readable within `limit` (and before the header deadline); false on wake-up or hang-up
  /// without data.
  bool wait_readable(std::chrono::milliseconds limit) const;
  /// End of the head in the buffer (one past its empty line), or npos.
  [[nodiscard]] std::size_t head_end() const;

  /// A header block longer than this is sent at once.
  static constexpr std::size_t kHoldLimit = 8192;

  int fd_;
  SSL* ssl_;
  int wake_fd_;
  std::chrono::milliseconds io_timeout_;
  std::string remote_ip_, local_ip_;
  int remote_port_ = 0, local_port_ = 0;
  std::string held_;  ///< a header block write() has not sent yet
  // Not zeroed: only what a read wrote is used, and pages no read touched cost no memory.
  std::array<char, 16384> buffer_;
  std::size_t off_ = 0;
  std::size_t len_ = 0;
  std::optional<SteadyClock::time_point> deadline_;
  mutable bool timed_out_ = false;
  bool wrote_ = false;
  bool got_bytes_ = false;
  bool parsed_ = false;
};

/// A whole answer written outside cpp-httplib (408, 503 on the connection cap): a JSON error
/// document, and `Connection: close`.
[[nodiscard]] std::string plain_answer(int status, const char* reason, const std::string& code,
                                       const std::string& message,
                                       const std::string& extra_headers);

}  // namespace ehatune::server::detail
