// Paint selection in the session (issue #6, SPEC §6): Brush strokes, selection commands and
// channel calculations. Strokes and mask commands run as compute jobs on the render thread
// (segment/live_selection.hpp); this file validates, keeps the newest host copy of each mask
// (persistence, export, extract), reports JobProgress and SelectionState and asks for a fresh
// frame. Member functions of Session: everything here runs on the session's strand.
#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>
#include <string>

#include <boost/asio/post.hpp>

#include "io/read_progress.hpp"
#include "segment/channel_calc.hpp"
#include "segment/live_selection.hpp"
#include "segment/mask_stats.hpp"
#include "segment/selection_export.hpp"
#include "segment/weight_map.hpp"
#include "session/derived_channel.hpp"
#include "session/log.hpp"
#include "session/mask_store.hpp"
#include "session/scene_codec.hpp"
#include "session/selection_codec.hpp"
#include "session/session.hpp"

namespace fluocast::session {

namespace v1 = fluocast::v1;
namespace asio = boost::asio;

namespace {

constexpr std::uint32_t kSelectionViewId = 0;
constexpr std::size_t kMaxExportBytes = 16u << 20;  // stays well inside the transport's backlog bound
constexpr int kMaxDerivedChannels = 8;

core::Error denied(const char* what) { return core::make_error(core::ErrorCode::kPermissionDenied, what); }

const char* action_title(v1::SelectionCommand::Action action) {
  switch (action) {
    case v1::SelectionCommand::ACTION_UNDO: return "Undo selection";
    case v1::SelectionCommand::ACTION_REDO: return "Redo selection";
    case v1::SelectionCommand::ACTION_CLEAR: return "Clear selection";
    default: return "Selection";
  }
}

// An in-memory result as a derived channel.
core::Result<DerivedChannel> in_memory(core::Result<core::Volume> volume) {
  if (!volume) return volume.error();
  return DerivedChannel{std::make_shared<const core::Volume>(std::move(*volume)), {}, nullptr};
}

using StreamedWrite = std::function<core::Result<segment::StreamedCalcStats>(const std::filesystem::path&,
                                                                             const segment::StreamedCalcOptions&)>;

// A result of streamed operands: `write` computes it slab by slab into the job's raw NRRD (the
// first half of the progress), which is then opened streamed, read once by the open pass for its
// range grid and levels (the second half). `significant_bits` (0: from the result's maximum).
DerivedChannelTask streamed_derivation(StreamedWrite write, std::shared_ptr<const core::Timepoint> base,
                                       int significant_bits) {
  return [write = std::move(write), base = std::move(base),
          significant_bits](const DerivedChannelJob& job) -> core::Result<DerivedChannel> {
    auto file = std::make_shared<DerivedChannelFile>(job.target);  // removed unless the store keeps it
    segment::StreamedCalcOptions options;
    options.report = [&job](double fraction) { return job.report(0.5 * fraction); };
    auto written = write(job.target, options);
    if (!written) return written.error();
    io::ReadProgress* reading = nullptr;
    io::ReadProgress progress([&job, &reading](double fraction) {
      if (!job.report(0.5 + 0.5 * fraction) && reading != nullptr) reading->cancel();
    });
    reading = &progress;
    auto opened = open_streamed_derived_channel(job.target, *base, &progress);
    if (!opened) return opened.error();
    if (significant_bits > 0) {
      auto volume = std::make_shared<core::Volume>(*opened->volume);  // shares the source
      volume->set_significant_bits(significant_bits);
      opened->volume = std::move(volume);
    }
    opened->file = std::move(file);
    return opened;
  };
}

}  // namespace

void Session::start_selection() {
  if (closed_ || services_.masks == nullptr || services_.renderer == nullptr || !dataset_.timepoint) return;
  // Derived channels first (their masks are restored with the others below), in index order, on
  // the strand so that the masks are restored before any client's selection command runs (a
  // streamed one is surveyed, read once, as it opens). The first one missing or unreadable ends
  // the run, since later indices would no longer line up.
  if (dataset_.dataset->info().timepoint_count == 1 && !dataset_.timepoint->channels.empty()) {
    const glm::ivec3 dims = dataset_.timepoint->channels.front()->dims();
    for (int k = dataset_channels_; k < dataset_channels_ + kMaxDerivedChannels; ++k) {
      if (k != static_cast<int>(dataset_.timepoint->channels.size())) break;
      auto stored = services_.masks->load_channel(id_, k, dims);
      core::Result<DerivedChannel> channel = core::make_error(core::ErrorCode::kNotFound, "no stored channel");
      if (stored && !stored->streamed_file.empty()) {
        channel = open_streamed_derived_channel(stored->streamed_file, *dataset_.timepoint);
      } else if (stored) {
        channel = DerivedChannel{std::make_shared<const core::Volume>(std::move(stored->volume)), {}, nullptr};
      } else {
        channel = stored.error();
      }
      if (!channel) {
        if (channel.error().code != core::ErrorCode::kNotFound) {
          log(LogLevel::kWarning, "session", "stored channel skipped",
              {{"session", id_}, {"channel", std::to_string(k)}, {"detail", channel.error().message}});
        }
        break;
      }
      add_derived_channel(nullptr, 0, std::move(*channel), std::move(stored->name), /*persist=*/false);
    }
  }
  restore_selection_masks();
}

void Session::restore_selection_masks() {
  if (closed_ || services_.masks == nullptr || services_.renderer == nullptr || !dataset_.timepoint) return;
  const auto& channels = dataset_.timepoint->channels;
  for (int c = 0; c < static_cast<int>(channels.size()); ++c) {
    auto stored = services_.masks->load(id_, c, channels[static_cast<std::size_t>(c)]->dims());
    if (!stored) {
      if (stored.error().code != core::ErrorCode::kNotFound) {
        log(LogLevel::kWarning, "session", "stored mask skipped",
            {{"session", id_}, {"channel", std::to_string(c)}, {"detail", stored.error().message}});
      }
      continue;
    }
    SelectionJobMeta meta;
    meta.job_id = next_job_id();  // shared with the other job owners (job_table.hpp)
    meta.channel = c;
    meta.title = "Restore selection";
    segment::MaskCommandSpec spec;
    spec.timepoint = dataset_.timepoint;
    spec.channel = c;
    spec.command = segment::MaskCommand::kRestore;
    spec.restore = std::make_shared<const core::Volume>(std::move(*stored));
    submit_selection_job(meta, segment::make_mask_command_job(std::move(spec), [weak = weak_from_this(), meta](auto result) {
      if (auto self = weak.lock()) {
        asio::post(self->strand_, [self, meta, result = std::move(result)]() mutable {
          self->on_selection_done(meta, std::move(result));
        });
      }
    }));
  }
}

void Session::submit_selection_job(const SelectionJobMeta& meta, render::ComputeJob job) {
  job.id = meta.job_id;  // CancelJob and ACTION_CANCEL_STROKE cancel just this job
  ++selection_jobs_;
  selection_job_ids_.push_back(meta.job_id);
  services_.renderer->submit_compute(render_key_, std::move(job));
}

bool Session::cancel_selection_job(std::uint64_t job_id) {
  // A derived channel's job stops at its next slab and reports CANCELLED.
  for (const auto& [id, cancelled] : derived_jobs_) {
    if (id == job_id) {
      cancelled->store(true);
      return true;
    }
  }
  if (job_id == 0 || std::find(selection_job_ids_.begin(), selection_job_ids_.end(), job_id) == selection_job_ids_.end()) {
    return false;
  }
  // The job reports CANCELLED through on_selection_done; the key's other jobs (labels) go on.
  services_.renderer->cancel_compute_job(render_key_, job_id);
  return true;
}

void Session::send_job_progress(const SelectionJobMeta& meta, int state, double fraction, const std::string& message) {
  if (meta.reply_only) return;
  v1::ServerMessage m;
  auto* p = m.mutable_job_progress();
  p->set_job_id(meta.job_id);
  p->set_kind(meta.title == "Stroke" ? "stroke" : "selection");
  p->set_title(meta.title);
  p->set_state(static_cast<v1::JobState>(state));
  p->set_fraction(static_cast<float>(fraction));
  p->set_message(message);
  p->set_cancellable(state == v1::JOB_STATE_RUNNING || state == v1::JOB_STATE_QUEUED);
  p->set_request_seq(meta.seq);
  p->set_client_id(meta.client);
  const OutboundMessage out = control_message(m);
  for (auto& client : clients_) send_control(client, out);
}

void Session::handle_brush(ClientState& client, std::uint64_t seq, const v1::Brush& brush) {
  if (!may_change_scene(client.role)) return send_error(client, denied("viewers cannot paint selections"), seq);
  if (brush.view_id() != kSelectionViewId) {
    return send_error(client, core::make_error(core::ErrorCode::kNotFound, "no such view"), seq);
  }
  if (services_.renderer == nullptr || !dataset_.timepoint) {
    return send_error(client, core::make_error(core::ErrorCode::kUnsupported, "no renderer"), seq);
  }
  const auto& channels = dataset_.timepoint->channels;
  if (brush.channel_index() >= channels.size() || brush.channel_index() >= scene_.channels.size()) {
    return send_error(client, core::make_error(core::ErrorCode::kNotFound, "no such channel"), seq);
  }
  if (selection_jobs_ >= options_.max_selection_jobs) {
    return send_error(client, core::make_error(core::ErrorCode::kResourceExhausted, "too many strokes waiting"), seq);
  }
  const core::Volume& volume = *channels[brush.channel_index()];
  StrokeContext context{&scene_, volume.dims(), volume.spacing_um(), width_, height_};
  auto request = stroke_from_proto(brush, context);
  if (!request) return send_error(client, request.error(), seq);

  SelectionJobMeta meta;
  meta.job_id = next_job_id();  // shared with the other job owners (job_table.hpp)
  meta.client = client.id;
  meta.seq = seq;
  meta.stroke_id = brush.stroke_id();
  meta.channel = static_cast<int>(brush.channel_index());
  meta.title = "Stroke";
  segment::StrokeSpec spec;
  spec.timepoint = dataset_.timepoint;
  spec.channel = meta.channel;
  spec.tf = scene_.channels[brush.channel_index()];
  spec.request = std::move(*request);
  // Seeds follow what the user sees: the job renders the tone-mapping weight map from the view.
  if (segment::tone_mapping_active(scene_, meta.channel)) spec.weight_scene = scene_;
  send_job_progress(meta, v1::JOB_STATE_QUEUED, 0.0, "");
  auto weak = weak_from_this();
  stroke_job_ids_.push_back(meta.job_id);
  submit_selection_job(
      meta,
      segment::make_stroke_job(
          std::move(spec),
          [weak, meta](const segment::SelectionProgress& progress) {
            if (auto self = weak.lock()) {
              asio::post(self->strand_, [self, meta, fraction = progress.fraction()] {
                if (!self->closed_) self->send_job_progress(meta, v1::JOB_STATE_RUNNING, fraction, "");
              });
            }
          },
          [weak, meta](core::Result<segment::SelectionOutcome> result) {
            if (auto self = weak.lock()) {
              asio::post(self->strand_, [self, meta, result = std::move(result)]() mutable {
                self->on_selection_done(meta, std::move(result));
              });
            }
          }));
}

void Session::on_selection_done(const SelectionJobMeta& meta, core::Result<segment::SelectionOutcome> result) {
  if (selection_jobs_ > 0) --selection_jobs_;
  std::erase(selection_job_ids_, meta.job_id);
  std::erase(stroke_job_ids_, meta.job_id);
  if (closed_) return;
  ClientState* client = find_client(meta.client);
  if (!result) {
    const bool cancelled = result.error().code == core::ErrorCode::kCancelled;
    send_job_progress(meta, cancelled ? v1::JOB_STATE_CANCELLED : v1::JOB_STATE_FAILED, 0.0,
                      cancelled ? "cancelled" : result.error().message);
    if (!cancelled && client != nullptr) send_error(*client, result.error(), meta.seq);
    return;
  }
  segment::SelectionOutcome& out = *result;
  const auto c = static_cast<std::size_t>(out.channel);
  if (selection_masks_.size() <= c) {
    selection_masks_.resize(c + 1);
    masks_dirty_.resize(c + 1, false);
  }
  const bool changed = !meta.reply_only;
  if (changed) {
    selection_masks_[c] = out.mask;
    masks_dirty_[c] = true;
  }
  send_job_progress(meta, v1::JOB_STATE_DONE, 1.0, "");

  SelectionSummary summary;
  summary.channel_index = static_cast<std::uint32_t>(out.channel);
  summary.stroke_id = meta.stroke_id;
  summary.stats = out.stats;
  summary.iterations = out.iterations;
  summary.converged = out.converged;
  summary.undo_steps = out.undo_steps;
  summary.redo_steps = out.redo_steps;
  v1::ServerMessage state;
  selection_state_to_proto(summary, state.mutable_selection_state());
  const OutboundMessage message = control_message(state);
  if (meta.reply_only) {
    if (client != nullptr) send_control(*client, message);
    return;
  }
  for (auto& each : clients_) send_control(each, message);
  schedule_mask_save();
  // The image changes (the tint), the scene does not: a new version, no new revision.
  version_++;
  if (client != nullptr) client->unreflected.push({version_, meta.seq});
  request_render();
}

void Session::handle_selection_command(ClientState& client, std::uint64_t seq, const v1::SelectionCommand& command) {
  using Action = v1::SelectionCommand;
  const bool query = command.action() == Action::ACTION_QUERY || command.action() == Action::ACTION_EXPORT_TIFF;
  if (!query && !may_change_scene(client.role)) return send_error(client, denied("viewers cannot change selections"), seq);
  if (services_.renderer == nullptr || !dataset_.timepoint) {
    return send_error(client, core::make_error(core::ErrorCode::kUnsupported, "no renderer"), seq);
  }
  const auto& channels = dataset_.timepoint->channels;
  if (command.channel_index() >= channels.size()) {
    return send_error(client, core::make_error(core::ErrorCode::kNotFound, "no such channel"), seq);
  }
  const int channel = static_cast<int>(command.channel_index());
  const auto mask_of = [&]() -> std::shared_ptr<const core::Volume> {
    return static_cast<std::size_t>(channel) < selection_masks_.size() ? selection_masks_[static_cast<std::size_t>(channel)]
                                                                       : nullptr;
  };
  segment::MaskCommand mask_command = segment::MaskCommand::kQuery;
  switch (command.action()) {
    case Action::ACTION_UNDO: mask_command = segment::MaskCommand::kUndo; break;
    case Action::ACTION_REDO: mask_command = segment::MaskCommand::kRedo; break;
    case Action::ACTION_CLEAR: mask_command = segment::MaskCommand::kClear; break;
    case Action::ACTION_QUERY: mask_command = segment::MaskCommand::kQuery; break;
    case Action::ACTION_CANCEL_STROKE:
      // Cancels this session's running and queued strokes (not its mask commands or label jobs);
      // each reports CANCELLED.
      for (std::uint64_t id : stroke_job_ids_) services_.renderer->cancel_compute_job(render_key_, id);
      return;
    case Action::ACTION_EXPORT_TIFF: return export_selection(client, seq, channel);
    case Action::ACTION_EXTRACT_TO_CHANNEL:
    case Action::ACTION_DELETE_FROM_CHANNEL: {
      auto mask = mask_of();
      if (!mask) return send_error(client, core::make_error(core::ErrorCode::kNotFound, "the channel has no selection"), seq);
      const bool extract = command.action() == Action::ACTION_EXTRACT_TO_CHANNEL;
      const std::string base = static_cast<std::size_t>(channel) < dataset_.dataset->info().channels.size()
                                   ? dataset_.dataset->info().channels[static_cast<std::size_t>(channel)].name
                                   : "channel " + std::to_string(channel);
      // Shared, immutable inputs: the computation runs off the strand.
      std::shared_ptr<const core::Volume> volume = channels[static_cast<std::size_t>(channel)];
      const std::string title = extract ? "Extract selection" : "Delete selection";
      if (volume->is_streamed() || mask->is_streamed()) {
        // No recipe: a time series refuses it (derive_channel_off_strand).
        return derive_channel_off_strand(
            client, seq,
            streamed_derivation(
                [volume, mask, extract](const std::filesystem::path& target, const segment::StreamedCalcOptions& o) {
                  return extract ? segment::write_extract_selection(target, *volume, *mask, o)
                                 : segment::write_delete_selection(target, *volume, *mask, o);
                },
                dataset_.timepoint, volume->significant_bits()),
            base + (extract ? " (selection)" : " (selection removed)"), title);
      }
      // The recipe keeps the mask as it is now: on a time series the same (spatial) selection
      // applies to this channel at every timepoint, also after the selection changes.
      DerivedRecipe recipe = [mask, channel, extract](const core::Timepoint& earlier) -> core::Result<core::Volume> {
        const auto c = static_cast<std::size_t>(channel);
        if (c >= earlier.channels.size() || !earlier.channels[c] || earlier.channels[c]->is_streamed()) {
          return core::make_error(core::ErrorCode::kNotFound, "the timepoint lacks the selection's channel in memory");
        }
        return extract ? segment::extract_selection(*earlier.channels[c], *mask)
                       : segment::delete_selection(*earlier.channels[c], *mask);
      };
      return derive_channel_off_strand(
          client, seq,
          [recipe, shown = dataset_.timepoint](const DerivedChannelJob&) { return in_memory(recipe(*shown)); },
          base + (extract ? " (selection)" : " (selection removed)"), title, recipe);
    }
    default:
      return send_error(client, core::make_error(core::ErrorCode::kInvalidArgument, "unknown selection action"), seq);
  }
  if (selection_jobs_ >= options_.max_selection_jobs) {
    return send_error(client, core::make_error(core::ErrorCode::kResourceExhausted, "too many selection jobs waiting"), seq);
  }
  SelectionJobMeta meta;
  meta.job_id = next_job_id();  // shared with the other job owners (job_table.hpp)
  meta.client = client.id;
  meta.seq = seq;
  meta.channel = channel;
  meta.title = action_title(command.action());
  meta.reply_only = mask_command == segment::MaskCommand::kQuery;
  segment::MaskCommandSpec spec;
  spec.timepoint = dataset_.timepoint;
  spec.channel = channel;
  spec.command = mask_command;
  submit_selection_job(meta, segment::make_mask_command_job(std::move(spec), [weak = weak_from_this(), meta](auto result) {
    if (auto self = weak.lock()) {
      asio::post(self->strand_, [self, meta, result = std::move(result)]() mutable {
        self->on_selection_done(meta, std::move(result));
      });
    }
  }));
}

void Session::export_selection(ClientState& client, std::uint64_t seq, int channel) {
  const auto c = static_cast<std::size_t>(channel);
  auto mask = c < selection_masks_.size() ? selection_masks_[c] : nullptr;
  auto stats = mask ? segment::compute_mask_stats(*mask) : core::Result<segment::MaskStats>(segment::MaskStats{});
  if (!mask || !stats || stats->empty()) {
    return send_error(client, core::make_error(core::ErrorCode::kNotFound, "the channel has no selection"), seq);
  }
  // Written plane by plane off the strand (a streamed channel's sparse mask is never made whole);
  // the mask is immutable, so the task shares it.
  const std::uint64_t selected = stats->selected_voxels;
  run_off_strand([weak = weak_from_this(), mask = std::move(mask), requester = client.id, seq, channel, selected,
                  session_id = id_] {
    auto self = weak.lock();
    if (!self) return;
    // io writes files (atomically); a private temporary file is the way to the bytes.
    core::Result<std::string> bytes = [&]() -> core::Result<std::string> {
      std::error_code ec;
      std::random_device random;
      const auto path = std::filesystem::temp_directory_path(ec) /
                        ("fluocast-export-" + session_id + "-" + std::to_string(random()) + ".tif");
      if (ec) return core::make_error(core::ErrorCode::kIo, "no temporary folder for the export");
      auto written = segment::write_selection_tiff(path, *mask);
      std::string out;
      const auto size = written ? std::filesystem::file_size(path, ec) : 0;
      const bool too_large = written && !ec && size > kMaxExportBytes;
      if (written && !ec && !too_large) {
        std::ifstream in(path, std::ios::binary);
        out.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
      }
      std::filesystem::remove(path, ec);
      if (!written) return written.error();
      if (too_large) {
        return core::make_error(core::ErrorCode::kResourceExhausted,
                                "the mask is too large to download; use `fluocast segment` for masks this size");
      }
      if (out.empty()) return core::make_error(core::ErrorCode::kIo, "the export could not be read");
      return out;
    }();
    asio::post(self->strand_, [self, bytes = std::move(bytes), requester, seq, channel, selected]() mutable {
      if (self->closed_) return;
      ClientState* client = self->find_client(requester);
      if (client == nullptr) return;
      if (!bytes) return self->send_error(*client, bytes.error(), seq);
      v1::ServerMessage m;
      auto* e = m.mutable_selection_export();
      e->set_channel_index(static_cast<std::uint32_t>(channel));
      e->set_file_name("selection-c" + std::to_string(channel) + ".tif");
      e->set_tiff(std::move(*bytes));
      e->set_selected_voxels(selected);
      self->send_control(*client, control_message(m));
    });
  });
}

void Session::handle_channel_calculation(ClientState& client, std::uint64_t seq, const v1::ChannelCalculation& calc) {
  if (!may_change_scene(client.role)) return send_error(client, denied("viewers cannot add channels"), seq);
  if (!dataset_.timepoint) return send_error(client, core::make_error(core::ErrorCode::kUnsupported, "no dataset"), seq);
  auto op = channel_op_from_proto(calc.op());
  if (!op) return send_error(client, op.error(), seq);
  const auto& channels = dataset_.timepoint->channels;
  const bool unary = *op == segment::ChannelOp::kInvert;
  if (calc.channel_a() >= channels.size() || (!unary && calc.channel_b() >= channels.size())) {
    return send_error(client, core::make_error(core::ErrorCode::kNotFound, "no such channel"), seq);
  }
  if (calc.name().size() > 128) {
    return send_error(client, core::make_error(core::ErrorCode::kInvalidArgument, "channel name is too long"), seq);
  }
  std::shared_ptr<const core::Volume> a = channels[calc.channel_a()];
  std::shared_ptr<const core::Volume> b = unary ? nullptr : channels[calc.channel_b()];
  std::string name = calc.name();
  if (name.empty()) {
    name = std::string(segment::channel_op_name(*op)) + "(" + std::to_string(calc.channel_a()) +
           (unary ? "" : ", " + std::to_string(calc.channel_b())) + ")";
  }
  if (a->is_streamed() || (b && b->is_streamed())) {
    // No recipe: a time series refuses it (derive_channel_off_strand).
    return derive_channel_off_strand(
        client, seq,
        streamed_derivation(
            [op = *op, a, b](const std::filesystem::path& target, const segment::StreamedCalcOptions& o) {
              return segment::write_calculation(target, op, *a, b.get(), o);
            },
            dataset_.timepoint, 0),
        std::move(name), "Channel calculation");
  }
  // The operands by index, so that on a time series each timepoint's own channels are used.
  DerivedRecipe recipe = [op = *op, a_index = calc.channel_a(), b_index = calc.channel_b(),
                          unary](const core::Timepoint& earlier) -> core::Result<core::Volume> {
    const auto present = [&](std::uint32_t c) {
      return c < earlier.channels.size() && earlier.channels[c] && !earlier.channels[c]->is_streamed();
    };
    if (!present(a_index) || (!unary && !present(b_index))) {
      return core::make_error(core::ErrorCode::kNotFound, "the timepoint lacks an operand channel in memory");
    }
    auto result = segment::calculate(op, *earlier.channels[a_index], unary ? nullptr : earlier.channels[b_index].get());
    if (result) result->compute_range();
    return result;
  };
  derive_channel_off_strand(
      client, seq, [recipe, shown = dataset_.timepoint](const DerivedChannelJob&) { return in_memory(recipe(*shown)); },
      std::move(name), "Channel calculation", recipe);
}

void Session::derive_channel_off_strand(ClientState& client, std::uint64_t seq, DerivedChannelTask compute,
                                        std::string name, std::string title, DerivedRecipe recipe) {
  // Refused up front what add_derived_channel would refuse, so no work is wasted.
  if (dataset_.dataset->info().timepoint_count > 1 && !recipe) {
    // Made again for every timepoint shown, a streamed channel would be written to disk and read
    // back at each step of playback: refused rather than stalling the session.
    return send_error(client,
                      core::make_error(core::ErrorCode::kUnsupported,
                                       "new channels of a time series need channels held in memory; this one is "
                                       "streamed from disk (use a single timepoint or `fluocast segment`)"),
                      seq);
  }
  if (static_cast<int>(dataset_.timepoint->channels.size()) - dataset_channels_ >= kMaxDerivedChannels) {
    return send_error(client, core::make_error(core::ErrorCode::kResourceExhausted, "too many derived channels"), seq);
  }
  if (selection_jobs_ >= options_.max_selection_jobs) {
    return send_error(client, core::make_error(core::ErrorCode::kResourceExhausted, "too many selection jobs waiting"), seq);
  }
  ++selection_jobs_;
  SelectionJobMeta meta;
  meta.job_id = next_job_id();  // shared with the other job owners (job_table.hpp)
  meta.client = client.id;
  meta.seq = seq;
  meta.title = std::move(title);
  auto cancelled = std::make_shared<std::atomic<bool>>(false);
  derived_jobs_.emplace_back(meta.job_id, cancelled);
  DerivedChannelJob job;
  job.job_id = meta.job_id;
  // A result of streamed operands goes where a restart finds it (the state directory), else to a
  // temporary file that goes with the channel.
  if (services_.masks != nullptr) {
    job.target = services_.masks->calculation_path(id_, meta.job_id);
  } else {
    std::error_code ec;
    job.target = std::filesystem::temp_directory_path(ec) /
                 ("fluocast-" + id_ + ".calc" + std::to_string(meta.job_id) + ".nrrd");
  }
  // Progress is posted at most every 100 ms; the session's end cancels the job too.
  auto last_report = std::make_shared<std::chrono::steady_clock::time_point>();
  job.report = [weak = weak_from_this(), meta, cancelled, last_report](double fraction) -> core::Status {
    auto self = weak.lock();
    if (!self || cancelled->load()) return core::make_error(core::ErrorCode::kCancelled, "cancelled");
    const auto now = std::chrono::steady_clock::now();
    if (now - *last_report >= std::chrono::milliseconds(100)) {
      *last_report = now;
      asio::post(self->strand_, [self, meta, fraction] {
        if (!self->closed_) self->send_job_progress(meta, v1::JOB_STATE_RUNNING, fraction, "");
      });
    }
    return {};
  };
  send_job_progress(meta, v1::JOB_STATE_RUNNING, 0.0, "");
  std::shared_ptr<const core::Timepoint> base = dataset_.timepoint;
  // The task holds the session weakly: a session that ends meanwhile stops the job at its next slab.
  run_off_strand([weak = weak_from_this(), compute = std::move(compute), job = std::move(job), name = std::move(name),
                  meta, base = std::move(base), recipe = std::move(recipe)]() mutable {
    if (weak.expired()) return;
    auto result = compute(job);
    auto self = weak.lock();
    if (!self) return;
    asio::post(self->strand_, [self, result = std::move(result), name = std::move(name), meta, base = std::move(base),
                               recipe = std::move(recipe)]() mutable {
      if (self->selection_jobs_ > 0) --self->selection_jobs_;
      bool asked_to_stop = false;  // by CancelJob: the job's progress says so, no Error follows
      std::erase_if(self->derived_jobs_, [&](const auto& entry) {
        if (entry.first != meta.job_id) return false;
        asked_to_stop = entry.second->load();
        return true;
      });
      if (self->closed_) return;
      // A time series waited on this timepoint for the new channel (time_waits_for_channel): the
      // seek or playback step wished meanwhile goes on once the channel is in.
      struct ResumeTime {
        Session& session;
        ~ResumeTime() { session.load_wanted_timepoint(); }
      } resume_time{*self};
      ClientState* client = self->find_client(meta.client);
      if (result && self->dataset_.timepoint != base) {
        result = core::make_error(core::ErrorCode::kCancelled, "the dataset changed during the calculation");
      }
      if (!result) {
        const bool cancelled = result.error().code == core::ErrorCode::kCancelled;
        self->send_job_progress(meta, cancelled ? v1::JOB_STATE_CANCELLED : v1::JOB_STATE_FAILED, 0.0,
                                cancelled ? "cancelled" : result.error().message);
        if (client != nullptr && !(cancelled && asked_to_stop)) self->send_error(*client, result.error(), meta.seq);
        return;
      }
      self->send_job_progress(meta, v1::JOB_STATE_DONE, 1.0, "");
      self->add_derived_channel(client, meta.seq, std::move(*result), std::move(name), true, std::move(recipe));
    });
  });
}

void Session::add_derived_channel(ClientState* client, std::uint64_t seq, DerivedChannel channel, std::string name,
                                  bool persist, DerivedRecipe recipe) {
  const core::DatasetInfo& info = dataset_.dataset->info();
  const bool series = info.timepoint_count > 1;
  if (series && !recipe) {
    if (client == nullptr) return;  // a stored channel of one timepoint does not fit a series
    return send_error(*client,
                      core::make_error(core::ErrorCode::kUnsupported,
                                       "new channels of a time series need channels held in memory"),
                      seq);
  }
  if (static_cast<int>(dataset_.timepoint->channels.size()) - dataset_channels_ >= kMaxDerivedChannels) {
    if (client == nullptr) return;
    return send_error(*client, core::make_error(core::ErrorCode::kResourceExhausted, "too many derived channels"), seq);
  }
  std::shared_ptr<const core::Timepoint> shared = grow_timepoint(*dataset_.timepoint, channel);
  core::DatasetInfo grown = info;
  grown.channel_count = static_cast<int>(shared->channels.size());
  core::ChannelInfo channel_info;
  channel_info.name = std::move(name);
  channel_info.color = core::default_channel_color(grown.channel_count - 1, grown.channel_count);
  grown.channels.push_back(channel_info);
  if (series) {
    // Kept as its recipe: every timepoint shown from now on is completed by it (time_handler.cpp).
    if (!series_base_) {
      if (dataset_.stored) {
        series_base_ = [stored = dataset_.stored](int t) { return stored->timepoint(t); };
      } else {
        series_base_ = [own = dataset_.dataset](int t) { return own->timepoint(t); };
      }
    }
    series_recipes_.push_back(std::move(recipe));
    dataset_.dataset = make_derived_series(grown, series_base_, series_recipes_, dataset_channels_);
    derived_timepoints_.clear();  // they lack the new channel
    remember_derived_timepoint(shared);
  } else {
    dataset_.dataset = core::Dataset::from_timepoints(grown, {shared});
  }
  dataset_.timepoint = shared;
  core::ChannelParams params;
  params.color = channel_info.color;
  int visible = 0;
  for (const auto& p : scene_.channels) visible += p.visible && p.alpha > 0.0f ? 1 : 0;
  params.visible = visible < 8;  // the ray caster casts at most 8 channels at once
  scene_.channels.push_back(params);
  // A time series' recipes are not stored: after a restart the session shows the dataset's own
  // channels (its saved scene never lists derived ones, save_now).
  if (persist && !series && services_.masks != nullptr) {
    if (channel.file) {
      services_.masks->save_streamed_channel(id_, grown.channel_count - 1, std::move(channel.file), channel_info.name);
    } else {
      services_.masks->save_channel(id_, grown.channel_count - 1, channel.volume, channel_info.name);
    }
  }
  log(LogLevel::kInfo, "session", "channel added", {{"session", id_}, {"name", channel_info.name}});
  // Every client (the sender included) needs the new DatasetInfo and scene.
  v1::ServerMessage m;
  auto* state = m.mutable_scene_state();
  dataset_info_to_proto(grown, state->mutable_dataset());
  scene_.revision++;
  scene_to_proto(scene_, dataset_.name, state->mutable_scene());
  const OutboundMessage out = control_message(m);
  for (auto& each : clients_) send_control(each, out);
  version_++;
  if (client != nullptr) client->unreflected.push({version_, seq});
  schedule_save();
  request_render();
}

void Session::schedule_mask_save() {
  if (services_.masks == nullptr || mask_save_scheduled_) return;
  mask_save_scheduled_ = true;
  mask_save_timer_.expires_after(options_.mask_save_delay);
  mask_save_timer_.async_wait([weak = weak_from_this()](const boost::system::error_code& ec) {
    if (ec) return;
    if (auto self = weak.lock()) self->save_masks_now();
  });
}

void Session::save_masks_now() {
  mask_save_scheduled_ = false;
  if (services_.masks == nullptr || closed_) return;
  // Derived channels are stored too (add_derived_channel), so their masks are kept like the others.
  for (std::size_t c = 0; c < masks_dirty_.size(); ++c) {
    if (!masks_dirty_[c]) continue;
    masks_dirty_[c] = false;
    services_.masks->save(id_, static_cast<int>(c), selection_masks_[c]);
  }
}

}  // namespace fluocast::session
