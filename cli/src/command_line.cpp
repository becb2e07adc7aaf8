#include "ehatune/cli/command_line.hpp"

#include <functional>
#include <map>
#include <ostream>

#include "commands.hpp"
#include "ehatune/spec/spec_error.hpp"

namespace ehatune::cli {

namespace {
constexpr const char* kUsage = R"(usage: ehatune <command> [options]

Engine (runs here, no server needed):
  paper [--json] [--threads N] [--seed S] [--no-warm-start]
                         the paper's experiment on the reference rig: ZN, PSO, Tables I and II
  simulate SPEC.json     one closed-loop run of the spec's controller; prints JSON
  tune SPEC.json [--threads N] [--quiet]
                         the spec's tuning job; prints JSON (progress on stderr)
  spec [SPEC.json]       the normalised spec, every default filled in ({} when no file)

SPEC.json may be - for standard input. `{}` is the paper job.
Exit codes: 0 done, 1 job or simulation failed, 2 bad usage or bad spec, 3 server unreachable.
)";

using Command = std::function<int(const std::vector<std::string>&, std::ostream&, std::ostream&)>;
}  // namespace

int run(const std::vector<std::string>& args, std::ostream& out, std::ostream& err) {
  const std::map<std::string, Command> commands{
      {"paper", paper_command},
      {"simulate", simulate_command},
      {"tune", tune_command},
      {"spec", spec_command},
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
  } catch (const spec::SpecError& e) {
    err << "ehatune " << args[0] << ": bad spec: " << e.what() << "\n";
    return kExitBadUsage;
  } catch (const std::invalid_argument& e) {
    err << "ehatune " << args[0] << ": " << e.what() << "\n";
    return kExitBadUsage;
  }
}

}  // namespace ehatune::cli
