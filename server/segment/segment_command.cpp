#include "segment/segment_command.hpp"

#include <charconv>
#include <cmath>

#include "segment/seed_growth.hpp"

namespace fluocast::segment {

namespace {

core::Error bad(std::string message) { return core::make_error(core::ErrorCode::kInvalidArgument, std::move(message)); }

core::Result<int> parse_int(std::string_view option, std::string_view text) {
  int v = 0;
  auto [p, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (ec != std::errc() || p != text.data() + text.size()) return bad(std::string(option) + " needs an integer");
  return v;
}

core::Result<double> parse_double(std::string_view option, std::string_view text) {
  // std::from_chars for double is available in libstdc++ 11+.
  double v = 0.0;
  auto [p, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (ec != std::errc() || p != text.data() + text.size() || !std::isfinite(v)) {
    return bad(std::string(option) + " needs a number");
  }
  return v;
}

}  // namespace

core::Result<SegmentCommand> parse_segment_command(std::span<const std::string_view> args) {
  SegmentCommand cmd;
  cmd.request.brush.iterations = kDefaultBatchIterations;
  bool have_channel = false;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string_view option = args[i];
    if (i + 1 >= args.size()) return bad(std::string(option) + " needs a value");
    const std::string_view value = args[++i];
    if (option == "--dataset") {
      cmd.dataset = std::string(value);
    } else if (option == "--out") {
      cmd.out = std::string(value);
    } else if (option == "--channel" || option == "--timepoint" || option == "--iterations") {
      auto v = parse_int(option, value);
      if (!v) return v.error();
      if (*v < 0) return bad(std::string(option) + " must be >= 0");
      if (option == "--channel") { cmd.channel = *v; have_channel = true; }
      else if (option == "--timepoint") cmd.timepoint = *v;
      else cmd.request.brush.iterations = *v;
    } else if (option == "--threshold" || option == "--falloff" || option == "--edge-falloff") {
      auto v = parse_double(option, value);
      if (!v) return v.error();
      if (option == "--threshold") cmd.request.brush.seed_threshold = *v;
      else if (option == "--falloff") cmd.request.brush.value_falloff = *v;
      else cmd.request.brush.edge_falloff = *v;
    } else if (option == "--seed") {
      auto s = parse_seed(value);
      if (!s) return s.error();
      cmd.request.seeds.push_back(*s);
    } else {
      return bad("unknown option " + std::string(option));
    }
  }
  if (cmd.dataset.empty()) return bad("--dataset is required");
  if (cmd.out.empty()) return bad("--out is required");
  if (!have_channel) return bad("--channel is required");
  if (cmd.request.seeds.empty()) return bad("at least one --seed x,y,z is required");
  if (auto s = validate(cmd.request.brush); !s) return s.error();
  return cmd;
}

}  // namespace fluocast::segment
