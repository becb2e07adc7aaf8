#include "spec_input.hpp"

#include <fstream>
#include <iostream>
#include <iterator>
#include <sstream>

#include "arguments.hpp"
#include "ehatune/wire/job_spec_json.hpp"

namespace ehatune::cli {

std::string read_text(const std::string& path) {
  if (path == "-") {
    return std::string(std::istreambuf_iterator<char>(std::cin), std::istreambuf_iterator<char>());
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) throw UsageError("cannot read spec file \"" + path + "\"");
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

JobSpec read_spec(const std::string& path) {
  return wire::parse_job_spec_text(read_text(path));
}

}  // namespace ehatune::cli
