#include <cstdlib>
#include <map>
#include <ostream>
#include <stdexcept>

#include "commands.hpp"
#include "ehatune/cli/command_line.hpp"
#include "ehatune/server/config.hpp"
#include "ehatune/server/config_file.hpp"
#include "ehatune/server/serve.hpp"

namespace ehatune::cli {

// The command line only collects the flags (command_line.cpp declares one per
// server::setting_names() entry, plus --config and --print-config); the server's own parser
// resolves them with the environment and the config file (flags > environment > file > defaults)
// and checks them.
int serve_command(const Arguments& a, std::ostream& out, std::ostream& err) {
  const std::map<std::string, std::string>& flags = a.options();
  server::EffectiveConfig effective;
  try {
    effective = server::resolve_config(flags, [](const char* name) { return std::getenv(name); });
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  if (a.flag("print-config")) {
    out << server::format_config(effective);
    return kExitOk;
  }
  const server::ServerConfig& config = effective.config;
  try {
    return server::serve(config, out, err);
  } catch (const std::runtime_error& e) {
    err << "ehatune serve: " << e.what() << "\n";
    return kExitBadUsage;
  }
}

}  // namespace ehatune::cli
