#include "identify_inputs.hpp"

#include <array>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <ostream>
#include <vector>

#include "ehatune/cli/command_line.hpp"
#include "ehatune/wire/job_spec_json.hpp"
#include "remote.hpp"
#include "spec_input.hpp"

namespace ehatune::cli {

using nlohmann::json;

namespace {

std::string trim(const std::string& s) {
  const auto first = s.find_first_not_of(" \t\r");
  if (first == std::string::npos) return "";
  const auto last = s.find_last_not_of(" \t\r");
  return s.substr(first, last - first + 1);
}

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> out;
  std::size_t start = 0;
  while (true) {
    const auto comma = line.find(',', start);
    out.push_back(trim(line.substr(start, comma == std::string::npos ? comma : comma - start)));
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return out;
}

}  // namespace

json read_data_csv(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw UsageError("cannot read data file \"" + path + "\"");
  const auto where = [&](std::size_t line) { return path + ":" + std::to_string(line) + ": "; };
  std::string text;
  std::size_t line_no = 0;
  // Header.
  std::vector<std::string> header;
  while (std::getline(in, text)) {
    ++line_no;
    if (trim(text).empty()) continue;
    header = split(text);
    break;
  }
  if (header.empty())
    throw UsageError(where(line_no) + "no header (expected t,u,x_p or t,x_r,x_p)");
  int col_t = -1, col_in = -1, col_xp = -1;
  std::string input_name;
  for (std::size_t c = 0; c < header.size(); ++c) {
    const std::string& h = header[c];
    int* slot = nullptr;
    if (h == "t") {
      slot = &col_t;
    } else if (h == "x_p") {
      slot = &col_xp;
    } else if (h == "u" || h == "x_r") {
      if (!input_name.empty() && input_name != h) {
        throw UsageError(where(line_no) +
                         "both u and x_r: give the command u (open loop) or the reference x_r "
                         "(closed loop), not both");
      }
      input_name = h;
      slot = &col_in;
    } else {
      throw UsageError(where(line_no) + "unknown column \"" + h +
                       "\" (expected t,u,x_p or t,x_r,x_p)");
    }
    if (*slot >= 0) throw UsageError(where(line_no) + "column \"" + h + "\" given twice");
    *slot = static_cast<int>(c);
  }
  if (col_t < 0 || col_in < 0 || col_xp < 0) {
    throw UsageError(where(line_no) + "expected the columns t,u,x_p or t,x_r,x_p, got \"" +
                     trim(text) + "\"");
  }
  std::array<std::vector<double>, 3> columns;  // t, input, x_p
  const std::array<int, 3> index{col_t, col_in, col_xp};
  const std::array<std::string, 3> names{"t", input_name, "x_p"};
  while (std::getline(in, text)) {
    ++line_no;
    if (trim(text).empty()) continue;
    const std::vector<std::string> fields = split(text);
    if (fields.size() != header.size()) {
      throw UsageError(where(line_no) + "expected " + std::to_string(header.size()) +
                       " values, got " + std::to_string(fields.size()));
    }
    for (std::size_t k = 0; k < 3; ++k) {
      const std::string& f = fields[static_cast<std::size_t>(index[k])];
      char* end = nullptr;
      errno = 0;
      const double v = f.empty() ? NAN : std::strtod(f.c_str(), &end);
      if (f.empty() || end != f.c_str() + f.size() || !std::isfinite(v) || errno == ERANGE) {
        throw UsageError(where(line_no) + names[k] + " = \"" + f + "\" is not a finite number");
      }
      columns[k].push_back(v);
    }
    if (columns[0].size() > kMaxDataSamples) {
      throw UsageError(where(line_no) + "more than " + std::to_string(kMaxDataSamples) +
                       " samples");
    }
  }
  return json{{"t", columns[0]}, {input_name, columns[1]}, {"x_p", columns[2]}};
}

void apply_data_option(const Arguments& a, json& spec) {
  const auto file = a.option("data");
  if (!file) return;
  if (!spec.is_object()) {
    throw wire::SpecError("wrong_type", "",
                          "/: expected an object, got " + std::string(spec.type_name()));
  }
  spec["data"] = read_data_csv(*file);
}

std::optional<int> apply_plant_from(const Arguments& a, const client::Client& c, json& spec,
                                    std::ostream& err) {
  const auto id = a.option("plant-from");
  if (!id) return std::nullopt;
  const auto result = c.result(*id);
  if (!result) return report_error("submit", result.error(), err);
  const json& raw = result->raw;
  const auto plant = raw.find("plant");
  if (plant == raw.end() || !plant->is_object()) {
    err << "ehatune submit: job " << *id
        << " has no fitted plant in its result (only a tuner.method identify job has one)\n";
    return kExitBadUsage;
  }
  if (!spec.is_object()) {
    throw wire::SpecError("wrong_type", "",
                          "/: expected an object, got " + std::string(spec.type_name()));
  }
  spec["plant"] = *plant;
  return std::nullopt;
}

JobSpec read_spec_with_data(const Arguments& a) {
  json spec = wire::parse_json_text(read_text(a.positional().at(0)));
  apply_data_option(a, spec);
  return wire::parse_job_spec(spec);
}

}  // namespace ehatune::cli
