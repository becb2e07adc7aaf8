#include "ehatune/server/config_file.hpp"

#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <stdexcept>

namespace ehatune::server {

namespace {

constexpr std::string_view kDatabaseFile = "ehatune.db";

std::string_view trim(std::string_view s) {
  const auto first = s.find_first_not_of(" \t\r");
  if (first == std::string_view::npos) return {};
  const auto last = s.find_last_not_of(" \t\r");
  return s.substr(first, last - first + 1);
}

std::string read_file(const std::string& path, const std::string& what) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::invalid_argument(what + " " + path + ": cannot be read");
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) throw std::invalid_argument(what + " " + path + ": cannot be read");
  return text.str();
}

std::string default_db(const std::string& data_dir) {
  return (std::filesystem::path(data_dir) / kDatabaseFile).string();
}

}  // namespace

std::vector<ConfigLine> parse_config_text(std::string_view text, std::string_view file) {
  const auto& names = setting_names();
  std::vector<ConfigLine> out;
  std::set<std::string, std::less<>> seen;
  std::size_t number = 0;
  std::size_t start = 0;
  while (start <= text.size()) {
    const std::size_t end = std::min(text.find('\n', start), text.size());
    std::string_view line = text.substr(start, end - start);
    start = end + 1;
    ++number;
    const std::string where = std::string(file) + ":" + std::to_string(number);
    line = trim(line);
    if (line.empty() || line.front() == '#') continue;
    const std::size_t eq = line.find('=');
    if (eq == std::string_view::npos) {
      throw std::invalid_argument(where + ": expected `name = value`");
    }
    const std::string name(trim(line.substr(0, eq)));
    std::string_view value = trim(line.substr(eq + 1));
    if (value.size() >= 2 && value.front() == '"') {
      const std::size_t close = value.find('"', 1);
      if (close == std::string_view::npos) throw std::invalid_argument(where + ": unclosed quote");
      const std::string_view rest = trim(value.substr(close + 1));
      if (!rest.empty() && rest.front() != '#') {
        throw std::invalid_argument(where + ": text after the quoted value");
      }
      value = value.substr(1, close - 1);
    } else {
      // A trailing comment starts at " #" (or a tab before the #).
      for (std::size_t i = 1; i < value.size(); ++i) {
        if (value[i] == '#' && (value[i - 1] == ' ' || value[i - 1] == '\t')) {
          value = trim(value.substr(0, i));
          break;
        }
      }
    }
    if (name == "config") {
      throw std::invalid_argument(where + ": a config file cannot name another config file");
    }
    if (std::find(names.begin(), names.end(), name) == names.end()) {
      std::string known;
      for (const std::string& n : names) known += (known.empty() ? "" : ", ") + n;
      throw std::invalid_argument(where + ": unknown setting \"" + name + "\" (known: " + known +
                                  ")");
    }
    if (!seen.insert(name).second) {
      throw std::invalid_argument(where + ": \"" + name + "\" is set twice");
    }
    out.push_back(ConfigLine{name, std::string(value), number});
  }
  return out;
}

std::string default_data_dir(const Environment& env) {
  if (const char* state = env("STATE_DIRECTORY"); state && *state) {
    // systemd may list several directories, separated by ':'; the first is ours.
    const std::string_view s(state);
    return std::string(s.substr(0, s.find(':')));
  }
  if (::geteuid() == 0) return "/var/lib/ehatune";
  if (const char* xdg = env("XDG_STATE_HOME"); xdg && *xdg) {
    return (std::filesystem::path(xdg) / "ehatune").string();
  }
  if (const char* home = env("HOME"); home && *home) {
    return (std::filesystem::path(home) / ".local" / "state" / "ehatune").string();
  }
  throw std::invalid_argument(
      "no data directory: set --data-dir (or EHATUNE_DATA_DIR), or --db for the database file");
}

std::vector<std::string> load_auth_tokens(const std::string& path) {
  const std::string text = read_file(path, "auth-tokens file");
  std::vector<std::string> tokens;
  std::istringstream lines(text);
  std::string raw;
  std::size_t number = 0;
  while (std::getline(lines, raw)) {
    ++number;
    const std::string_view line = trim(raw);
    if (line.empty() || line.front() == '#') continue;
    const bool valid_chars = std::all_of(line.begin(), line.end(), [](char c) {
      const auto u = static_cast<unsigned char>(c);
      return std::isalnum(u) || c == '-' || c == '.' || c == '_' || c == '~' || c == '+' ||
             c == '/' || c == '=';
    });
    if (line.size() < 16 || line.size() > 4096 || !valid_chars) {
      throw std::invalid_argument(
          "auth-tokens file " + path + ":" + std::to_string(number) +
          ": a token must be 16 to 4096 characters of A-Z a-z 0-9 - . _ ~ + / = (e.g. `openssl "
          "rand -hex 32`)");
    }
    tokens.emplace_back(line);
  }
  if (tokens.empty()) {
    throw std::invalid_argument("auth-tokens file " + path +
                                ": no tokens (an empty file would leave the service open)");
  }
  return tokens;
}

EffectiveConfig resolve_config(const std::map<std::string, std::string>& flags,
                               const Environment& env) {
  const auto& names = setting_names();
  for (const auto& [name, value] : flags) {
    if (name != "config" && std::find(names.begin(), names.end(), name) == names.end()) {
      throw std::invalid_argument("unknown setting \"" + name + "\"");
    }
  }
  EffectiveConfig out;
  std::map<std::string, std::string> source;
  for (const std::string& name : names) source[name] = "default";

  // The config file.
  if (const auto it = flags.find("config"); it != flags.end()) {
    out.config_file = it->second;
    out.config_source = "flag --config";
  } else if (const char* c = env("EHATUNE_CONFIG"); c && *c) {
    out.config_file = c;
    out.config_source = "environment EHATUNE_CONFIG";
  }
  if (!out.config_file.empty()) {
    const std::string text = read_file(out.config_file, "config file");
    for (const ConfigLine& l : parse_config_text(text, out.config_file)) {
      const std::string where = "file " + out.config_file + ":" + std::to_string(l.line);
      apply_setting(out.config, l.name, l.value, out.config_file + ":" + std::to_string(l.line));
      source[l.name] = where;
    }
  }
  // The environment, then the flags.
  for (const std::string& name : names) {
    const std::string variable = environment_variable(name);
    if (const char* value = env(variable.c_str())) {
      apply_setting(out.config, name, value, variable);
      source[name] = "environment " + variable;
    }
  }
  for (const std::string& name : names) {
    if (const auto it = flags.find(name); it != flags.end()) {
      apply_setting(out.config, name, it->second, "--" + name);
      source[name] = "flag --" + name;
    }
  }

  // Derived defaults.
  ServerConfig& c = out.config;
  if (c.data_dir.empty()) c.data_dir = default_data_dir(env);
  if (c.db.empty()) {
    c.db = default_db(c.data_dir);
    source["db"] = "default (data-dir/" + std::string(kDatabaseFile) + ")";
  }
  if (!c.auth_tokens_file.empty()) c.auth_tokens = load_auth_tokens(c.auth_tokens_file);
  validate(c);
  validate(store_options(c));

  for (const std::string& name : names) {
    out.settings.push_back(EffectiveSetting{name, setting_value(c, name), source[name]});
  }
  return out;
}

std::string format_config(const EffectiveConfig& config) {
  std::ostringstream out;
  out << "# ehatune serve: effective configuration (flags > environment > config file > "
         "defaults)\n";
  out << "# config file: "
      << (config.config_file.empty() ? std::string("none")
                                     : config.config_file + " (" + config.config_source + ")")
      << "\n";
  std::size_t width = 0;
  for (const EffectiveSetting& s : config.settings) {
    width = std::max(width, s.name.size() + 5 + s.value.size());
  }
  for (const EffectiveSetting& s : config.settings) {
    // Quoted when it would not read back otherwise (empty, or with a '#').
    const bool quote = s.value.empty() || s.value.find('#') != std::string::npos;
    const std::string value = quote ? "\"" + s.value + "\"" : s.value;
    std::string line = s.name + " = " + value;
    std::string comment = s.source;
    if (s.name == "auth-tokens") {
      comment += s.value.empty()
                     ? ", authentication off"
                     : ", " + std::to_string(config.config.auth_tokens.size()) + " token(s)";
    }
    out << (s.value.empty() ? "# " : "") << line << std::string(width + 2 - line.size(), ' ')
        << "# " << comment << "\n";
  }
  return out.str();
}

SqliteStoreOptions store_options(const ServerConfig& config) {
  SqliteStoreOptions o;
  o.path = config.db;
  o.checkpoint_every = config.checkpoint_every;
  o.checkpoint_seconds = config.checkpoint_seconds;
  o.retention = config.retention;
  return o;
}

void prepare_data_dir(const ServerConfig& config) {
  if (config.db != default_db(config.data_dir)) return;
  std::error_code ec;
  const bool created = std::filesystem::create_directories(config.data_dir, ec);
  if (ec) {
    throw std::runtime_error("cannot create the data directory " + config.data_dir + ": " +
                             ec.message() + " (set --data-dir or --db)");
  }
  if (created) {
    // Jobs are lab data: only this user may read them. An existing directory keeps its mode.
    std::filesystem::permissions(config.data_dir, std::filesystem::perms::owner_all,
                                 std::filesystem::perm_options::replace, ec);
  }
}

}  // namespace ehatune::server
