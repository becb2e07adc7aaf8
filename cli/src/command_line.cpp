#include "ehatune/cli/command_line.hpp"

#include <functional>
#include <map>
#include <ostream>

#include "commands.hpp"
#include "ehatune/wire/spec_error.hpp"

namespace ehatune::cli {

namespace {
constexpr const char* kUsage = R"(usage: ehatune <command> [options]

Engine (runs here, no server needed):
  paper [--json] [--threads N] [--seed S] [--no-warm-start]
                         the paper's experiment on the reference rig: ZN, PSO, Tables I and II
                         (through the service with --url or EHATUNE_URL; --local: here)
  simulate SPEC.json     one closed-loop run of the spec's controller; prints JSON
                         (on the service with --url or EHATUNE_URL; --local: here)
  tune SPEC.json [--threads N] [--quiet]
                         the spec's tuning job; prints JSON (progress on stderr)
  spec [SPEC.json]       the normalised spec, every default filled in ({} when no file)

Service:
  serve [--host 127.0.0.1] [--port 8080] [--threads N] [--max-running-jobs K] [--queue-limit Q]
        [--db PATH|:memory:] [--data-dir DIR] [--checkpoint-every N] [--checkpoint-seconds S]
        [--retention 30d] [--auth-tokens FILE] [--config FILE] [--print-config]
                         the HTTP/JSON tuning service, until SIGTERM or SIGINT; jobs live in an
                         SQLite database (default DIR/ehatune.db) and survive restarts and
                         crashes. Settings also from EHATUNE_<NAME> variables and a config file
                         (flags > environment > file > defaults; --print-config shows them);
                         access log on stderr

Against the service (--url URL, else EHATUNE_URL, else http://127.0.0.1:8080):
  submit SPEC.json [--wait] [--quiet] [--wait-timeout S] [--idempotency-key K]
                         submit a tuning job; --wait follows it (progress on stderr) to its end
  wait ID [--quiet] [--wait-timeout S]
                         follow a job to its end
  status ID              the job: status, progress, best so far
  history ID [--since N] its gbest history, one entry per iteration
  result ID              its result: gains, cost, metrics, trace
  cancel ID              cancel it (a running job stops within one iteration)
  list [--status S] [--limit N] [--cursor ID]
                         jobs, newest first
  Each also takes --output json|table (default: table on a terminal, else json; simulate: json),
  --token T (else EHATUNE_TOKEN; sent as a bearer token) and --timeout S (each request, 30).
  Ctrl-C while following a job asks whether to cancel it; no (or no terminal) detaches.

SPEC.json may be - for standard input. `{}` is the paper job.
Exit codes: 0 done, 1 job or simulation failed or cancelled, 2 bad usage or bad spec,
3 server unreachable (or unable to serve: 429, 5xx), 130 detached from a job by Ctrl-C.
)";

using Command = std::function<int(const std::vector<std::string>&, std::ostream&, std::ostream&)>;
}  // namespace

int run(const std::vector<std::string>& args, std::ostream& out, std::ostream& err) {
  const std::map<std::string, Command> commands{
      {"paper", paper_command},   {"simulate", simulate_command}, {"tune", tune_command},
      {"spec", spec_command},     {"serve", serve_command},       {"submit", submit_command},
      {"wait", wait_command},     {"status", status_command},     {"history", history_command},
      {"result", result_command}, {"cancel", cancel_command},     {"list", list_command},
  };
  if (args.empty() || args[0] == "help" || args[0] == "--help" || args[0] == "-h") {
    (args.empty() ? err : out) << kUsage;
    return args.empty() ? kExitBadUsage : kExitOk;
  }
  const auto it = commands.find(args[0]);
  if (it == commands.end()) {
    err << "ehatune: unknown command \"" << args[0] << "\"\n\n" << kUsage;
    return kExitBadUsage;
  }
  try {
    return it->second(std::vector<std::string>(args.begin() + 1, args.end()), out, err);
  } catch (const UsageError& e) {
    err << "ehatune " << args[0] << ": " << e.what() << "\n";
    return kExitBadUsage;
  } catch (const wire::SpecError& e) {
    err << "ehatune " << args[0] << ": bad spec: " << e.what() << "\n";
    return kExitBadUsage;
  } catch (const std::invalid_argument& e) {
    err << "ehatune " << args[0] << ": " << e.what() << "\n";
    return kExitBadUsage;
  }
}

}  // namespace ehatune::cli
