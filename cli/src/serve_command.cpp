#include <cstdlib>
#include <ostream>
#include <stdexcept>

#include "commands.hpp"
#include "ehatune/cli/command_line.hpp"
#include "ehatune/server/config.hpp"
#include "ehatune/server/serve.hpp"

namespace ehatune::cli {

int serve_command(const std::vector<std::string>& args, std::ostream& out, std::ostream& err) {
  const auto& names = server::setting_names();
  const Arguments a(args, {}, std::set<std::string>(names.begin(), names.end()));
  if (!a.positional().empty()) throw UsageError("serve takes no positional arguments");
  server::ServerConfig config;
  try {
    server::apply_environment(config, [](const char* name) { return std::getenv(name); });
    for (const std::string& name : names) {
      if (const auto value = a.option(name))
        server::apply_setting(config, name, *value, "--" + name);
    }
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  try {
    return server::serve(config, out, err);
  } catch (const std::runtime_error& e) {
    err << "ehatune serve: " << e.what() << "\n";
    return kExitBadUsage;
  }
}

}  // namespace ehatune::cli
