#include "app/cli.hpp"

#include "app/serve_options.hpp"

#include <array>
#include <string_view>

namespace fluocast::app {

namespace {

struct Command {
  std::string_view name;
  std::string_view summary;
  int (*run)(Args, std::ostream&, std::ostream&);
};

constexpr std::array kCommands{
    Command{"serve", "start the render server (HTTP + WebSocket); see fluocast serve --help", &run_serve},
    Command{"info", "print a dataset's metadata (fluocast info PATH [--json])", &run_info},
    Command{"render", "render one view of a dataset to a PNG, headless", &run_render},
    Command{"bench", "benchmark the renderer (fluocast bench render ...)", &run_bench},
    Command{"segment", "grow a selection from seed voxels on the GPU, write an 8-bit mask TIFF", &run_segment},
    Command{"brainbow", "Synthetic Brainbow labels of a channel as a 32-bit label TIFF", &run_brainbow},
    Command{"track", "label every timepoint and link cells through time, write tracks CSV", &run_track},
};

void print_help(std::ostream& out) {
  out << "usage: fluocast <command> [options]\n"
         "       fluocast --version | --help\n\n"
         "fluocast renders confocal microscopy volumes offscreen and streams them to browsers.\n\n"
         "commands:\n";
  for (const auto& command : kCommands) {
    std::string left = "  " + std::string(command.name);
    left.resize(12, ' ');
    out << left << command.summary << "\n";
  }
  // The server is what most people start, so its options (with defaults) are listed right here.
  out << "\nfluocast serve options:\n";
  print_serve_options(out);
  out << "\nRun `fluocast <command> --help` for the options of the other commands and their defaults.\n";
}

}  // namespace

int run_cli(Args args, std::ostream& out, std::ostream& err) {
  if (args.empty()) {
    print_help(err);
    return 2;
  }
  const std::string_view first = args.front();
  if (first == "--help" || first == "-h" || first == "help") {
    print_help(out);
    return 0;
  }
  if (first == "--version" || first == "-V") {
    out << "fluocast " << FLUOCAST_VERSION << "\n";
    return 0;
  }
  for (const auto& command : kCommands) {
    if (command.name == first) return command.run(args.subspan(1), out, err);
  }
  err << "fluocast: unknown command '" << first << "' (see fluocast --help)\n";
  return 2;
}

}  // namespace fluocast::app
