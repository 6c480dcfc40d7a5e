// fluocast: parse, dispatch, report start-up failures with a distinct exit code.
#include <exception>
#include <iostream>
#include <string_view>
#include <vector>

#include "app/cli.hpp"

int main(int argc, char** argv) {
  std::vector<std::string_view> args(argv + 1, argv + argc);
  try {
    return fluocast::app::run_cli(args, std::cout, std::cerr);
  } catch (const std::exception& e) {
    // Only start-up edges may throw (e.g. thread creation); everything else reports values.
    std::cerr << "fluocast: fatal: " << e.what() << "\n";
    return 3;
  }
}
