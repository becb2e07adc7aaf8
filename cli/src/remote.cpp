#include "remote.hpp"

#include <fcntl.h>
#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <iostream>
#include <ostream>
#include <stdexcept>

#include "ehatune/cli/command_line.hpp"
#include "progress.hpp"

namespace ehatune::cli {

namespace {

const char* env(const char* name) {
  const char* v = std::getenv(name);
  return v != nullptr && *v != '\0' ? v : nullptr;
}

// --- Ctrl-C ----------------------------------------------------------------------------------

std::atomic<bool> g_interrupted{false};
static_assert(std::atomic<bool>::is_always_lock_free);

extern "C" void on_sigint(int) {
  g_interrupted.store(true);
}

/// SIGINT sets a flag while this lives (no SA_RESTART: a blocking read of the answer to the
/// prompt is interrupted by a second Ctrl-C); the previous disposition comes back after.
class SigintFlag {
 public:
  SigintFlag() {
    g_interrupted = false;
    struct sigaction action {};
    action.sa_handler = on_sigint;
    sigemptyset(&action.sa_mask);
    action.sa_flags = 0;
    installed_ = ::sigaction(SIGINT, &action, &previous_) == 0;
  }
  ~SigintFlag() {
    if (installed_) ::sigaction(SIGINT, &previous_, nullptr);
  }
  SigintFlag(const SigintFlag&) = delete;
  SigintFlag& operator=(const SigintFlag&) = delete;

  [[nodiscard]] static bool raised() { return g_interrupted.load(); }

 private:
  struct sigaction previous_ {};
  bool installed_ = false;
};

/// Asks on the terminal; false (no) when there is no terminal to ask on, on EOF, or on a second
/// Ctrl-C.
bool ask_yes(const std::string& question) {
  if (::isatty(STDIN_FILENO) == 0) return false;
  const int fd = ::open("/dev/tty", O_RDWR | O_NOCTTY | O_CLOEXEC);
  if (fd < 0) return false;
  g_interrupted = false;
  const std::string prompt = question + " [y/N] ";
  if (::write(fd, prompt.data(), prompt.size()) < 0) {
    ::close(fd);
    return false;
  }
  std::string answer;
  bool newline = false;
  for (;;) {
    char ch = 0;
    const ssize_t n = ::read(fd, &ch, 1);
    if (n <= 0 || g_interrupted) break;  // EOF, an error, or EINTR from a second Ctrl-C
    if (ch == '\n') {
      newline = true;
      break;
    }
    if (answer.size() < 16) answer += ch;
  }
  if (!newline) (void)!::write(fd, "\n", 1);
  ::close(fd);
  return !answer.empty() && (answer[0] == 'y' || answer[0] == 'Y');
}

}  // namespace

bool wants_service(const Arguments& a) {
  if (a.flag("local")) return false;
  return a.option("url").has_value() || env("EHATUNE_URL") != nullptr;
}

client::Client make_client(const Arguments& a) {
  std::string url = kDefaultUrl;
  if (const char* e = env("EHATUNE_URL")) url = e;
  if (const auto u = a.option("url")) url = *u;
  client::ClientOptions options;
  if (const char* t = env("EHATUNE_TOKEN")) options.bearer_token = t;
  if (const auto t = a.option("token")) options.bearer_token = *t;
  if (const char* f = env("EHATUNE_CACERT")) options.ca_file = f;
  if (const auto f = a.option("cacert")) options.ca_file = *f;
  if (const auto t = a.option("timeout")) {
    double seconds = 0;
    const auto [ptr, ec] = std::from_chars(t->data(), t->data() + t->size(), seconds);
    if (ec != std::errc() || ptr != t->data() + t->size() || !(seconds > 0) ||
        !std::isfinite(seconds)) {
      throw UsageError("--timeout expects a positive number of seconds, got \"" + *t + "\"");
    }
    options.timeout = std::chrono::milliseconds(static_cast<std::int64_t>(seconds * 1000 + 0.5));
    if (options.timeout.count() == 0) options.timeout = std::chrono::milliseconds(1);
    options.connect_timeout = std::min(options.connect_timeout, options.timeout);
  }
  try {
    return client::Client(url, options);
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string(e.what()) + " (from " +
                     (a.option("url") ? "--url" : "EHATUNE_URL") + ")");
  }
}

bool is_terminal(const std::ostream& s) {
  if (&s == &std::cout) return ::isatty(STDOUT_FILENO) != 0;
  if (&s == &std::cerr) return ::isatty(STDERR_FILENO) != 0;
  return false;
}

OutputFormat output_format(const Arguments& a, const std::ostream& out,
                           OutputFormat when_not_terminal) {
  if (const auto o = a.option("output")) {
    if (*o == "json") return OutputFormat::json;
    if (*o == "table") return OutputFormat::table;
    if (*o == "csv") return OutputFormat::csv;
    throw UsageError("--output expects json, table or csv, got \"" + *o + "\"");
  }
  return is_terminal(out) ? OutputFormat::table : when_not_terminal;
}

int report_error(const std::string& command, const client::ClientError& e, std::ostream& err) {
  err << "ehatune " << command << ": ";
  switch (e.kind) {
    case client::ErrorKind::http:
      if (e.http_status == 400 && !e.path.empty() && e.path.front() == '/') {
        // As the local commands print a SpecError (its message starts with the path).
        err << "bad spec: " << (e.message.starts_with(e.path) ? "" : e.path + ": ") << e.message
            << " (" << e.code << ")\n";
      } else {
        err << e.describe() << "\n";
      }
      if (e.http_status == 401 || e.http_status == 403) {
        err << "  (the service wants a bearer token: --token T or EHATUNE_TOKEN)\n";
      }
      if (e.http_status == 409) return kExitJobFailed;
      if (e.http_status == 429 || e.http_status >= 500) return kExitUnreachable;
      return kExitBadUsage;
    case client::ErrorKind::transport:
    case client::ErrorKind::timeout:
      err << e.describe() << "\n"
          << "  (is `ehatune serve` running there? the URL comes from --url or EHATUNE_URL)\n";
      return kExitUnreachable;
    case client::ErrorKind::protocol:
      err << e.describe() << " (is that an ehatune service?)\n";
      return kExitUnreachable;
    case client::ErrorKind::interrupted:
      err << e.describe() << "\n";
      return kExitInterrupted;
  }
  return kExitUnreachable;
}

int exit_code_of(const client::JobInfo& job) {
  return job.status == client::JobState::failed || job.status == client::JobState::cancelled
             ? kExitJobFailed
             : kExitOk;
}

FollowResult follow_job(const client::Client& client, const std::string& id,
                        const FollowSettings& settings, std::ostream& err) {
  FollowResult out;
  const auto first = client.get(id);
  if (!first) {
    out.kind = FollowResult::Kind::error;
    out.error = first.error();
    return out;
  }
  const SigintFlag sigint;  // before anything is shown: a Ctrl-C from here on is ours
  ProgressDisplay display(err, is_terminal(err), id, first->progress.iterations);
  if (settings.progress) display.start(std::string(client::to_string(first->status)));
  client::WaitOptions w;
  if (settings.progress) {
    w.on_progress = [&](const client::IterationProgress& p) { display.iteration(p); };
  }
  w.should_stop = [] { return SigintFlag::raised(); };
  if (settings.timeout) w.timeout = *settings.timeout;
  auto r = client.wait(id, w);
  if (r) {
    if (settings.progress) display.finish(*r);
    out.job = std::move(r).value();
    return out;
  }
  display.break_line();
  if (r.error().kind != client::ErrorKind::interrupted) {
    out.kind = FollowResult::Kind::error;
    out.error = r.error();
    return out;
  }
  if (!ask_yes("Cancel job " + id + " on the server?")) {
    out.kind = FollowResult::Kind::detached;
    return out;
  }
  const auto cancelled = client.cancel(id);
  if (!cancelled && cancelled.error().code != "job_finished") {
    out.kind = FollowResult::Kind::error;
    out.error = cancelled.error();
    return out;
  }
  err << (cancelled ? "cancelling " + id + " ...\n" : id + " had already finished\n");
  // A running job stops within one iteration.
  client::WaitOptions end;
  end.timeout = std::chrono::seconds(60);
  auto ended = client.wait(id, end);
  if (!ended) {
    out.kind = FollowResult::Kind::error;
    out.error = ended.error();
    return out;
  }
  if (settings.progress) display.finish(*ended);
  out.job = std::move(ended).value();
  return out;
}

int follow_exit(const FollowResult& r, const client::Client& client, const std::string& id,
                const std::string& command, std::ostream& err) {
  switch (r.kind) {
    case FollowResult::Kind::finished:
      return exit_code_of(*r.job);
    case FollowResult::Kind::detached:
      err << "detached from " << id << " (it goes on); follow it again with: ehatune wait " << id
          << " --url " << client.url() << "\n";
      return kExitInterrupted;
    case FollowResult::Kind::error:
      if (r.error.code == "wait_timeout") {
        err << "ehatune " << command << ": " << r.error.message << "\n";
        return kExitJobFailed;
      }
      return report_error(command, r.error, err);
  }
  return kExitUnreachable;
}

}  // namespace ehatune::cli
