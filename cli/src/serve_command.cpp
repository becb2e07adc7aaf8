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

int serve_command(const std::vector<std::string>& args, std::ostream& out, std::ostream& err) {
  const auto& names = server::setting_names();
  std::set<std::string> options(names.begin(), names.end());
  options.insert("config");
  const Arguments a(args, {"print-config"}, options);
  if (!a.positional().empty()) throw UsageError("serve takes no positional arguments");
  // Flags > environment > config file > defaults.
  std::map<std::string, std::string> flags;
  for (const std::string& name : options) {
    if (const auto value = a.option(name)) flags[name] = *value;
  }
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
