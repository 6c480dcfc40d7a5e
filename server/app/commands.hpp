#pragma once
// The CLI's subcommands, one function each (main.cpp only dispatches). Each returns the process
// exit code: 0 success, 1 expected failure (bad input: message on err), 2 usage error.
#include <ostream>
#include <span>
#include <string_view>

namespace fluocast::app {

using Args = std::span<const std::string_view>;  // arguments after the subcommand name

int run_serve(Args args, std::ostream& out, std::ostream& err);   // fluocast serve ...
int run_info(Args args, std::ostream& out, std::ostream& err);    // fluocast info PATH [--json]
int run_render(Args args, std::ostream& out, std::ostream& err);  // fluocast render ...
int run_bench(Args args, std::ostream& out, std::ostream& err);   // fluocast bench render ...
int run_segment(Args args, std::ostream& out, std::ostream& err);   // fluocast segment ... (mask from seeds)
int run_brainbow(Args args, std::ostream& out, std::ostream& err);  // fluocast brainbow ... (label TIFF)
int run_track(Args args, std::ostream& out, std::ostream& err);     // fluocast track ... (tracks CSV)

}  // namespace fluocast::app
