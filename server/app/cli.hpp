#pragma once
// Top-level command-line dispatch: `fluocast <command> [args]`, --help, --version.
#include <ostream>

#include "app/commands.hpp"

namespace fluocast::app {

// Returns the process exit code (see commands.hpp).
int run_cli(Args args, std::ostream& out, std::ostream& err);

}  // namespace fluocast::app
