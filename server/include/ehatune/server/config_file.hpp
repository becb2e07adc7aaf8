#pragma once
/// @file config_file.hpp
/// The effective configuration of `ehatune serve`: defaults, then a config file, then EHATUNE_*
/// environment variables, then flags (each later source wins), with where every value came from.
///
/// The config file (`--config FILE` or `EHATUNE_CONFIG`; none by default) holds `name = value`
/// lines with the names of the flags (`port = 8080`, `db = /var/lib/ehatune/ehatune.db`); blank
/// lines and lines starting with `#` are ignored, and so is ` # ...` after a value. A value may
/// be put in double quotes. Unknown names, repeated names and lines without `=` are errors that
/// name the file and line.

#include <functional>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "ehatune/server/config.hpp"
#include "ehatune/server/sqlite_job_store.hpp"

namespace ehatune::server {

/// One setting of a config file.
struct ConfigLine {
  std::string name;
  std::string value;
  std::size_t line = 0;  ///< 1-based
};

/// Parses config-file text; `file` names it in errors. Throws std::invalid_argument.
[[nodiscard]] std::vector<ConfigLine> parse_config_text(std::string_view text,
                                                        std::string_view file);

/// A setting's effective value and where it came from: "default", "file PATH:LINE",
/// "environment EHATUNE_X" or "flag --x".
struct EffectiveSetting {
  std::string name;
  std::string value;
  std::string source;
};

struct EffectiveConfig {
  ServerConfig config;                     ///< data-dir and db resolved, auth tokens read
  std::string config_file;                 ///< empty: none
  std::string config_source;               ///< where the config file's name came from
  std::vector<EffectiveSetting> settings;  ///< in setting_names() order
};

/// Environment lookup with std::getenv semantics (nullptr when unset).
using Environment = std::function<const char*(const char*)>;

/// Builds the configuration from defaults, the config file (`flags` "config", else
/// EHATUNE_CONFIG), the EHATUNE_* variables and `flags` (setting name -> value), resolves the
/// default data directory and database, and reads the auth tokens file. Throws
/// std::invalid_argument naming the source of a bad value.
[[nodiscard]] EffectiveConfig resolve_config(const std::map<std::string, std::string>& flags,
                                             const Environment& env);

/// `name = value  # source` lines, one per setting (itself a valid config file), after a
/// comment naming the config file. Tokens are never printed, only how many were read.
[[nodiscard]] std::string format_config(const EffectiveConfig& config);

/// Where the database lives by default: $STATE_DIRECTORY (systemd's StateDirectory=), else
/// /var/lib/ehatune for root, else $XDG_STATE_HOME/ehatune, else $HOME/.local/state/ehatune.
/// Throws std::invalid_argument when none of these can be found.
[[nodiscard]] std::string default_data_dir(const Environment& env);

/// The tokens of a tokens file: one per line, blank lines and `#` comments ignored, each 16 to
/// 4096 characters of `A-Z a-z 0-9 - . _ ~ + / =`. Throws std::invalid_argument (naming the
/// file and line, never the token) for an unreadable file, a bad token or a file without any.
[[nodiscard]] std::vector<std::string> load_auth_tokens(const std::string& path);

/// The store settings of a configuration.
[[nodiscard]] SqliteStoreOptions store_options(const ServerConfig& config);

/// Creates the data directory (and its parents, mode 0700) when the database is the default one
/// inside it. Throws std::runtime_error when it cannot.
void prepare_data_dir(const ServerConfig& config);

}  // namespace ehatune::server
