#pragma once
// What the commands that talk to the service share: the client from --url / EHATUNE_URL,
// --token / EHATUNE_TOKEN, --timeout and --cacert / EHATUNE_CACERT; --output; exit codes and
// messages for client errors; following a job with a progress display and Ctrl-C handling.

#include <chrono>
#include <iosfwd>
#include <optional>
#include <set>
#include <string>

#include "arguments.hpp"
#include "ehatune/client/client.hpp"

namespace ehatune::cli {

/// The service URL when neither --url nor EHATUNE_URL gives one.
inline constexpr const char* kDefaultUrl = "http://127.0.0.1:8080";

/// True when the command should go to the service: --url given or EHATUNE_URL set (and no
/// --local flag).
[[nodiscard]] bool wants_service(const Arguments& a);

/// The client of --url (else EHATUNE_URL, else kDefaultUrl), with --token (else EHATUNE_TOKEN)
/// --timeout SECONDS per request (default 30) and --cacert FILE (else EHATUNE_CACERT: the CA
/// bundle an https URL is checked against; empty: the system's). Throws UsageError for a bad URL
/// or timeout.
[[nodiscard]] client::Client make_client(const Arguments& a);

enum class OutputFormat { json, table, csv };
/// --output json|table|csv (CLI11 has checked which the command accepts); without it, `table` when
/// `out` is a terminal, else `json`.
[[nodiscard]] OutputFormat output_format(const Arguments& a, const std::ostream& out,
                                         OutputFormat when_not_terminal = OutputFormat::json);

/// True when `s` is this process's stdout or stderr and that is a terminal.
[[nodiscard]] bool is_terminal(const std::ostream& s);

/// Prints the error for people and returns the exit code: transport, timeout, protocol and
/// HTTP 429/5xx: 3 (server unreachable or unable); HTTP 409: 1; other HTTP 4xx: 2.
int report_error(const std::string& command, const client::ClientError& error, std::ostream& err);

/// The exit code of a job as it ended: 0 succeeded, 1 failed or cancelled; 0 while it runs.
[[nodiscard]] int exit_code_of(const client::JobInfo& job);

/// How following a job ended.
struct FollowResult {
  enum class Kind { finished, detached, error };
  Kind kind = Kind::finished;
  std::optional<client::JobInfo> job;  ///< finished: the job as it ended
  client::ClientError error;           ///< error
};

struct FollowSettings {
  bool progress = true;  ///< show progress on `err` (a bar on a terminal, plain lines otherwise)
  std::optional<std::chrono::milliseconds> timeout;  ///< give up following after this
  std::string command;                               ///< for messages: "submit", "wait", "paper"
};

/// Follows job `id` until it ends, with progress on `err`. Ctrl-C (SIGINT) while following: on
/// a terminal (stdin and /dev/tty) asks "Cancel job ID on the server? [y/N]"; yes cancels it and
/// follows it to its end (finished, status cancelled); anything else, or no terminal to ask
/// on, detaches (the job goes on) with a hint how to follow it again.
FollowResult follow_job(const client::Client& client, const std::string& id,
                        const FollowSettings& settings, std::ostream& err);

/// Prints what follow_job() ended with (the hint for a detach, the error) and returns the exit
/// code; for `finished`, prints nothing and returns exit_code_of(job).
int follow_exit(const FollowResult& r, const client::Client& client, const std::string& id,
                const std::string& command, std::ostream& err);

}  // namespace ehatune::cli
