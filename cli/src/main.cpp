#include <iostream>
#include <string>
#include <vector>

#include "ehatune/cli/command_line.hpp"

int main(int argc, char** argv) {
  const std::vector<std::string> args(argv + 1, argv + argc);
  return ehatune::cli::run(args, std::cout, std::cerr);
}
