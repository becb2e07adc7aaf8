#include "ehatune/wire/export_formats.hpp"

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <stdexcept>
#include <utility>

namespace ehatune::wire {

using nlohmann::json;

namespace {

/// `doc[key]`, or std::invalid_argument naming `where/key`.
const json& field(const json& doc, const std::string& key, const std::string& where) {
  if (!doc.is_object() || !doc.contains(key)) {
    throw std::invalid_argument("export: " + where + " has no \"" + key + "\"");
  }
  return doc.at(key);
}

double number(const json& doc, const std::string& key, const std::string& where) {
  const json& v = field(doc, key, where);
  if (!v.is_number()) {
    throw std::invalid_argument("export: " + where + "/" + key + " is " + v.type_name() +
                                ", expected a number");
  }
  return v.get<double>();
}

/// A number, or an empty field for null.
std::string csv_number(const json& v) {
  if (v.is_null()) return {};
  if (!v.is_number()) {
    throw std::invalid_argument(std::string("export: a CSV number is ") + v.type_name());
  }
  if (v.is_number_integer()) return std::to_string(v.get<long long>());
  if (v.is_number_unsigned()) return std::to_string(v.get<unsigned long long>());
  return shortest_number(v.get<double>());
}

/// Text for a comment: no control characters, and no `*`, which could close a C `/* */` or an
/// IEC `(* *)` comment.
std::string comment_text(std::string_view s) {
  std::string out;
  for (const char ch : s) {
    const auto u = static_cast<unsigned char>(ch);
    out += (u < 0x20 || u == 0x7f || ch == '*') ? '_' : ch;
  }
  return out;
}

/// "job-3" -> "JOB_3".
std::string identifier(std::string_view s) {
  std::string out;
  for (const char ch : s) {
    const auto u = static_cast<unsigned char>(ch);
    out += std::isalnum(u) != 0 && u < 0x80 ? static_cast<char>(std::toupper(u)) : '_';
  }
  return out;
}

/// One constant of a gains export: its name, value (nullopt: absent, with `why`), unit, meaning.
struct Constant {
  std::string name;
  std::optional<double> value;
  std::string unit;
  std::string meaning;
};

/// The constants both gains exports carry, in order.
std::vector<Constant> gain_constants(const json& result, const json& spec) {
  const json& g = field(result, "gains", "result");
  const json& sim = field(spec, "simulation", "spec");
  const json& plant = field(spec, "plant", "spec");
  std::vector<Constant> out{
      {"KP", number(g, "kp", "result/gains"), "V/m", "proportional gain (parallel form)"},
      {"KI", number(g, "ki", "result/gains"), "V/(m s)", "integral gain (parallel form)"},
      {"KD", number(g, "kd", "result/gains"), "V s/m", "derivative gain (parallel form)"},
  };
  const json& standard = field(g, "standard", "result/gains");
  if (standard.is_object()) {
    const json& ti = field(standard, "ti", "result/gains/standard");
    out.push_back({"TI", ti.is_null() ? std::nullopt : std::optional(ti.get<double>()), "s",
                   "integral time (standard form, ki = kp/ti)"});
    out.push_back({"TD", number(standard, "td", "result/gains/standard"), "s",
                   "derivative time (standard form, kd = kp td)"});
  }
  out.push_back({"LAMBDA", number(g, "lambda", "result/gains"), "1/s",
                 "SMC switching gain on s (u_sw = lambda s + k_s tanh(s'/phi))"});
  out.push_back({"K_S", number(g, "k_s", "result/gains"), "V", "SMC switching amplitude"});
  out.push_back({"PHI", number(g, "phi", "result/gains"), "1/s", "SMC boundary layer on s'"});
  out.push_back({"CONTROL_PERIOD", number(sim, "control_period", "spec/simulation"), "s",
                 "sample period T_c the gains were tuned at"});
  out.push_back({"U_MAX", number(plant, "u_max", "spec/plant"), "V",
                 "command rail: saturate u to [-U_MAX, U_MAX]"});
  return out;
}

/// The comment lines both gains exports start with.
std::vector<std::string> gains_preamble(const json& result, const GainsSource& source) {
  const json& g = field(result, "gains", "result");
  const std::string controller = field(g, "controller", "result/gains").get<std::string>();
  std::vector<std::string> lines;
  std::string title = "ehatune gains of " + comment_text(source.job_id);
  if (!source.name.empty()) title += " \"" + comment_text(source.name) + "\"";
  lines.push_back(title);
  lines.push_back("controller " + comment_text(controller) + ", cost " +
                  shortest_number(number(result, "cost", "result")));
  lines.push_back(controller == "pid" ? "PID: u = KP e + KI z + KD e', z += CONTROL_PERIOD e"
                                      : "SMC: s = KP e + KI z + KD e', u = u_eq + LAMBDA s + "
                                        "K_S tanh(s'/PHI)");
  return lines;
}

}  // namespace

std::optional<ExportFormat> export_format_from_string(std::string_view name) {
  if (name == "json") return ExportFormat::json;
  if (name == "csv") return ExportFormat::csv;
  if (name == "c") return ExportFormat::c_header;
  if (name == "st") return ExportFormat::structured_text;
  return std::nullopt;
}

std::string_view export_media_type(ExportFormat format) {
  switch (format) {
    case ExportFormat::json:
      return "application/json";
    case ExportFormat::csv:
      return "text/csv; charset=utf-8";
    case ExportFormat::c_header:
      return "text/x-c; charset=utf-8";
    case ExportFormat::structured_text:
      return "text/plain; charset=utf-8";
  }
  throw std::invalid_argument("export_media_type: unknown format " +
                              std::to_string(static_cast<int>(format)));
}

std::string shortest_number(double v) {
  if (!std::isfinite(v)) {
    throw std::invalid_argument("shortest_number: expected a finite value, got " +
                                std::to_string(v));
  }
  // nlohmann::json writes the shortest digits that read back as the same double, as the API's
  // JSON does: an export's numbers are the JSON's, character for character.
  return json(v).dump();
}

std::string real_literal(double v) {
  const std::string s = shortest_number(v);
  const std::size_t e = std::min(s.find_first_of("eE"), s.size());
  std::string out = s.substr(0, e);
  if (out.find('.') == std::string::npos) out.append(".0");
  if (e < s.size()) {
    out.push_back('E');
    out.append(s, e + 1);
  }
  return out;
}

std::string trace_csv(const json& result) {
  const json& trace = field(result, "trace", "result");
  constexpr std::array<const char*, 5> kColumns{"t", "x_r", "x_p", "e", "u"};
  std::array<const json*, kColumns.size()> columns{};
  for (std::size_t c = 0; c < kColumns.size(); ++c) {
    columns[c] = &field(trace, kColumns[c], "result/trace");
    if (!columns[c]->is_array() || columns[c]->size() != columns[0]->size()) {
      throw std::invalid_argument(std::string("export: result/trace/") + kColumns[c] +
                                  " must be an array as long as result/trace/t");
    }
  }
  std::string out = "t,x_r,x_p,e,u\n";
  for (std::size_t i = 0; i < columns[0]->size(); ++i) {
    for (std::size_t c = 0; c < kColumns.size(); ++c) {
      if (c > 0) out += ',';
      out += csv_number((*columns[c])[i]);
    }
    out += '\n';
  }
  return out;
}

std::string history_csv(const json& history, const std::vector<std::string>& parameters) {
  if (!history.is_array()) {
    throw std::invalid_argument(std::string("export: history is ") + history.type_name() +
                                ", expected an array");
  }
  std::vector<std::string> names = parameters;
  if (names.empty() && !history.empty()) {
    for (const auto& [name, value] : field(history[0], "gbest", "history/0").items()) {
      names.push_back(name);
    }
  }
  std::string out =
      "iteration,evaluations,gbest_cost,gbest_status,best_cost,mean_cost,failed,"
      "diversity";
  for (const std::string& n : names) out += ",gbest_" + n;
  out += '\n';
  for (std::size_t i = 0; i < history.size(); ++i) {
    const json& e = history[i];
    const std::string where = "history/" + std::to_string(i);
    out += csv_number(field(e, "iteration", where)) + ',' +
           csv_number(field(e, "evaluations", where)) + ',' +
           csv_number(field(e, "gbest_cost", where)) + ',' +
           field(e, "gbest_status", where).get<std::string>() + ',' +
           csv_number(field(e, "best_cost", where)) + ',' +
           csv_number(field(e, "mean_cost", where)) + ',' + csv_number(field(e, "failed", where)) +
           ',' + csv_number(field(e, "diversity", where));
    const json& gbest = field(e, "gbest", where);
    for (const std::string& n : names) out += ',' + csv_number(field(gbest, n, where + "/gbest"));
    out += '\n';
  }
  return out;
}

std::string gains_c_header(const json& result, const json& spec, const GainsSource& source) {
  const std::string guard = "EHATUNE_GAINS_" + identifier(source.job_id) + "_H";
  std::string out = "/*\n";
  for (const std::string& line : gains_preamble(result, source)) out += " * " + line + "\n";
  out += " */\n#ifndef " + guard + "\n#define " + guard + "\n\n";
  const std::string controller = identifier(
      field(field(result, "gains", "result"), "controller", "result/gains").get<std::string>());
  out += "#define EHATUNE_CONTROLLER_" + controller + " 1\n";
  for (const Constant& c : gain_constants(result, spec)) {
    if (c.value) {
      out += "#define EHATUNE_" + c.name + " " + real_literal(*c.value) + " /* " + c.unit + ": " +
             c.meaning + " */\n";
    } else {
      out += "/* EHATUNE_" + c.name + " undefined: no integral action */\n";
    }
  }
  out += "\n#endif /* " + guard + " */\n";
  return out;
}

std::string gains_structured_text(const json& result, const json& spec, const GainsSource& source) {
  std::string out;
  for (const std::string& line : gains_preamble(result, source)) out += "(* " + line + " *)\n";
  out += "VAR_GLOBAL CONSTANT\n";
  for (const Constant& c : gain_constants(result, spec)) {
    if (c.value) {
      out += "    EHATUNE_" + c.name + " : LREAL := " + real_literal(*c.value) + "; (* " + c.unit +
             ": " + c.meaning + " *)\n";
    } else {
      out += "    (* EHATUNE_" + c.name + " undefined: no integral action *)\n";
    }
  }
  out += "END_VAR\n";
  return out;
}

}  // namespace ehatune::wire
