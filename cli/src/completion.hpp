#pragma once
// The command table of `ehatune` (command_line.cpp) as data, and the shell completion scripts
// generated from it, so that completion always offers exactly what the parser accepts.

#include <string>
#include <vector>

namespace ehatune::cli {

/// One `--name` of a command.
struct OptionSpec {
  std::string name;                  ///< without "--"
  std::string value_name;            ///< "N", "FILE"; empty: a flag without a value
  std::string help;                  ///< one line
  std::vector<std::string> choices;  ///< the values it accepts (empty: any)
  std::string group;                 ///< help section ("Service"); empty: "options"
};

struct PositionalSpec {
  std::string name;  ///< "SPEC.json", "ID"
  std::string help;
  bool required = true;
};

struct CommandSpec {
  std::string name;
  std::string group;    ///< "Engine", "Service", "Against the service"
  std::string summary;  ///< one short line (the command list)
  std::string details;  ///< what `ehatune CMD --help` says first (empty: the summary)
  std::vector<PositionalSpec> positional;
  std::vector<OptionSpec> options;
  std::string example;  ///< a command line
};

/// Every subcommand of `ehatune` (besides `help` and `completion`).
[[nodiscard]] std::vector<CommandSpec> command_specs();

/// A bash completion script for `ehatune` (complete -F): commands, their options, the choices of
/// options that have them, files for SPEC.json and FILE values.
[[nodiscard]] std::string bash_completion(const std::vector<CommandSpec>& commands);
/// A zsh completion function (#compdef ehatune, for a file `_ehatune` in $fpath).
[[nodiscard]] std::string zsh_completion(const std::vector<CommandSpec>& commands);

}  // namespace ehatune::cli
