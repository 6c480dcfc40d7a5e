#include "label/batch.hpp"

#include <charconv>
#include <cmath>
#include <cstdlib>
#include <string>

#include "label/gpu_label_job.hpp"

namespace fluocast::label {
namespace {

core::Error invalid(std::string message) { return core::make_error(core::ErrorCode::kInvalidArgument, std::move(message)); }

core::Result<int> parse_int(std::string_view text, const char* what, int lo, int hi) {
  int v = 0;
  auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (ec != std::errc() || end != text.data() + text.size() || v < lo || v > hi) {
    return invalid(std::string(what) + " must be an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) +
                   "], got '" + std::string(text) + "'");
  }
  return v;
}

core::Result<std::uint64_t> parse_u64(std::string_view text, const char* what) {
  std::uint64_t v = 0;
  auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (ec != std::errc() || end != text.data() + text.size()) {
    return invalid(std::string(what) + " must be a non-negative integer, got '" + std::string(text) + "'");
  }
  return v;
}

core::Result<float> parse_float(std::string_view text, const char* what) {
  const std::string s(text);
  char* end = nullptr;
  const float v = std::strtof(s.c_str(), &end);
  if (s.empty() || end != s.c_str() + s.size() || !std::isfinite(v)) {
    return invalid(std::string(what) + " must be a finite number, got '" + s + "'");
  }
  return v;
}

// Options shared by both commands; returns true when `name` was one of them.
struct CommonOptions {
  std::string dataset;
  int channel = -1;
  bool cpu = false;
  BrainbowParams params;
  std::vector<MergePass> explicit_passes;
};

core::Result<bool> parse_common(std::string_view name, std::string_view value, CommonOptions& o) {
  if (name == "--dataset") {
    o.dataset = std::string(value);
  } else if (name == "--channel") {
    auto v = parse_int(value, "--channel", 0, 1 << 20);
    if (!v) return v.error();
    o.channel = *v;
  } else if (name == "--seed") {
    auto v = parse_u64(value, "--seed");
    if (!v) return v.error();
    if (*v > 0xffffffffu) return invalid("--seed must fit 32 bits");
    o.params.seed = static_cast<std::uint32_t>(*v);
  } else if (name == "--threshold") {
    auto v = parse_float(value, "--threshold");
    if (!v) return v.error();
    o.params.foreground_threshold = *v;
  } else if (name == "--preset") {
    if (value == "thesis") o.params.passes = thesis_brainbow_passes();
    else if (value == "cells") o.params.passes = thesis_cell_passes();
    else if (value == "tracking") o.params.passes = tracking_passes();
    else return invalid("--preset must be 'thesis', 'cells' or 'tracking'");
  } else if (name == "--pass") {
    auto p = parse_pass(value);
    if (!p) return p.error();
    o.explicit_passes.push_back(*p);
  } else {
    return false;
  }
  return true;
}

core::Status finish_common(CommonOptions& o) {
  if (o.dataset.empty()) return invalid("--dataset is required");
  if (o.channel < 0) return invalid("--channel is required");
  if (!o.explicit_passes.empty()) o.params.passes = o.explicit_passes;
  if (o.params.passes.empty()) o.params.passes = thesis_brainbow_passes();
  return validate(o.params);
}

// The option loop both commands share: --cpu, then NAME VALUE pairs tried against the common
// options first and then the command's own (`own` returns false for an unknown option).
template <typename OwnOption>
core::Status parse_options(std::span<const std::string_view> args, CommonOptions& common, OwnOption own) {
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string_view name = args[i];
    if (name == "--cpu") {
      common.cpu = true;
      continue;
    }
    if (i + 1 >= args.size()) return invalid("missing value after " + std::string(name));
    const std::string_view value = args[++i];
    auto handled = parse_common(name, value, common);
    if (!handled) return handled.error();
    if (*handled) continue;
    auto known = own(name, value);
    if (!known) return known.error();
    if (!*known) return invalid("unknown option " + std::string(name));
  }
  return finish_common(common);
}

}  // namespace

core::Result<MergePass> parse_pass(std::string_view spec) {
  MergePass pass;
  std::size_t start = 0;
  bool first = true;
  bool have_iterations = false;
  while (start <= spec.size()) {
    const std::size_t end = std::min(spec.find(':', start), spec.size());
    const std::string_view field = spec.substr(start, end - start);
    start = end + 1;
    if (first) {
      first = false;
      if (field == "gradient") pass.measure.kind = MeasureKind::kGradient;
      else if (field == "cell") pass.measure.kind = MeasureKind::kCell;
      else if (field == "constant") pass.measure.kind = MeasureKind::kConstant;
      else return invalid("pass must start with gradient, cell or constant, got '" + std::string(field) + "'");
      continue;
    }
    const std::size_t eq = field.find('=');
    if (eq == std::string_view::npos) return invalid("pass field '" + std::string(field) + "' is not key=value");
    const std::string_view key = field.substr(0, eq), value = field.substr(eq + 1);
    if (key == "iterations") {
      auto v = parse_int(value, "iterations", 0, kMaxIterationsPerPass);
      if (!v) return v.error();
      pass.iterations = *v;
      have_iterations = true;
    } else if (key == "size") {
      auto v = parse_u64(value, "size");
      if (!v) return v.error();
      pass.size_limit = *v;
    } else {
      auto v = parse_float(value, std::string(key).c_str());
      if (!v) return v.error();
      auto& c = pass.measure.cell;
      if (key == "sigma") pass.measure.sigma = *v;
      else if (key == "t1") c.t1 = *v;
      else if (key == "k1") c.k1 = *v;
      else if (key == "k2") c.k2 = *v;
      else if (key == "t3") c.t3 = *v;
      else if (key == "k3") c.k3 = *v;
      else if (key == "k4") c.k4 = *v;
      else return invalid("unknown pass field '" + std::string(key) + "'");
    }
    if (end == spec.size()) break;
  }
  if (!have_iterations) return invalid("pass needs iterations=N");
  if (auto s = validate(pass.measure); !s) return s.error();
  return pass;
}

core::Result<BrainbowCommand> parse_brainbow_command(std::span<const std::string_view> args) {
  BrainbowCommand cmd;
  CommonOptions common;
  auto parsed = parse_options(args, common, [&](std::string_view name, std::string_view value) -> core::Result<bool> {
    if (name == "--out") {
      cmd.out = std::string(value);
    } else if (name == "--components-csv") {
      cmd.components_csv = std::string(value);
    } else if (name == "--timepoint") {
      auto v = parse_int(value, "--timepoint", 0, 1 << 24);
      if (!v) return v.error();
      cmd.timepoint = *v;
    } else {
      return false;
    }
    return true;
  });
  if (!parsed) return parsed.error();
  if (cmd.out.empty()) return invalid("--out is required");
  cmd.dataset = common.dataset;
  cmd.channel = common.channel;
  cmd.cpu = common.cpu;
  cmd.params = common.params;
  return cmd;
}

core::Result<TrackCommand> parse_track_command(std::span<const std::string_view> args) {
  TrackCommand cmd;
  CommonOptions common;
  common.params.passes = tracking_passes();
  auto parsed = parse_options(args, common, [&](std::string_view name, std::string_view value) -> core::Result<bool> {
    if (name == "--out") {
      cmd.out = std::string(value);
    } else if (name == "--events-csv") {
      cmd.events_csv = std::string(value);
    } else if (name == "--first" || name == "--last") {
      auto v = parse_int(value, name == "--first" ? "--first" : "--last", 0, 1 << 24);
      if (!v) return v.error();
      (name == "--first" ? cmd.first_timepoint : cmd.last_timepoint) = *v;
    } else if (name == "--min-overlap") {
      auto v = parse_u64(value, "--min-overlap");
      if (!v) return v.error();
      cmd.track.min_overlap_voxels = std::max<std::uint64_t>(*v, 1);
    } else {
      return false;
    }
    return true;
  });
  if (!parsed) return parsed.error();
  if (cmd.out.empty()) return invalid("--out is required");
  if (cmd.last_timepoint >= 0 && cmd.last_timepoint < cmd.first_timepoint) return invalid("--last is before --first");
  cmd.dataset = common.dataset;
  cmd.channel = common.channel;
  cmd.cpu = common.cpu;
  cmd.params = common.params;
  return cmd;
}

core::Result<LabelVolume> brainbow_labels(const core::Volume& volume, const BrainbowParams& params,
                                          gpu::ShaderLibrary* shaders, const ProgressCallback& on_progress,
                                          int slice_iterations) {
  if (shaders == nullptr) return run_brainbow_cpu(volume, params, on_progress, slice_iterations);
  auto job = GpuLabelJob::create_brainbow(*shaders, volume, params);
  if (!job) return job.error();
  while (true) {
    auto p = job->step(slice_iterations);
    if (!p) return p.error();
    if (on_progress && !on_progress(*p)) return core::make_error(core::ErrorCode::kCancelled, "Brainbow cancelled");
    if (p->finished) break;
  }
  return job->read_labels();
}

core::Result<DatasetTracks> track_dataset(core::Dataset& dataset, int channel, int first, int last,
                                          const BrainbowParams& params, const TrackParams& track,
                                          gpu::ShaderLibrary* shaders,
                                          const std::function<void(int, const LabelVolume&)>& on_labels,
                                          const ProgressCallback& on_progress) {
  const auto& info = dataset.info();
  if (channel < 0 || channel >= info.channel_count) {
    return invalid("channel " + std::to_string(channel) + " does not exist (dataset has " +
                   std::to_string(info.channel_count) + ")");
  }
  if (last < 0) last = info.timepoint_count - 1;
  if (first < 0 || first > last || last >= info.timepoint_count) {
    return invalid("timepoint range " + std::to_string(first) + ".." + std::to_string(last) + " is outside 0.." +
                   std::to_string(info.timepoint_count - 1));
  }
  Tracker tracker(track);
  for (int t = first; t <= last; ++t) {
    auto tp = dataset.timepoint(t);
    if (!tp) return tp.error();
    const auto& channels = (*tp)->channels;
    if (channel >= static_cast<int>(channels.size()) || !channels[channel]) {
      return core::make_error(core::ErrorCode::kCorruptData, "timepoint " + std::to_string(t) + " lacks channel " +
                                                                 std::to_string(channel));
    }
    auto labels = brainbow_labels(*channels[channel], params, shaders);
    if (!labels) return labels.error();
    auto renamed = tracker.add_timepoint(*labels);
    if (!renamed) return renamed.error();
    if (on_labels) on_labels(t, *renamed);
    JobProgress p;
    p.iterations_done = t - first + 1;
    p.iterations_total = last - first + 1;
    p.finished = t == last;
    if (on_progress && !on_progress(p)) return core::make_error(core::ErrorCode::kCancelled, "tracking cancelled");
  }
  // The tracker counts from 0; report dataset timepoints.
  DatasetTracks out;
  out.tracks = tracker.tracks();
  out.points = tracker.points();
  out.events = tracker.events();
  out.optimal = tracker.all_matchings_optimal();
  shift_timepoints(first, out.tracks, out.points, out.events);
  return out;
}

}  // namespace fluocast::label
