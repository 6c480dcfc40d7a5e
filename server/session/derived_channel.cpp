#include "session/derived_channel.hpp"

#include <algorithm>
#include <limits>

#include "core/level_chain.hpp"
#include "io/open_dataset.hpp"

namespace fluocast::session {

namespace fs = std::filesystem;

DerivedChannelFile::~DerivedChannelFile() {
  if (kept_) return;
  std::error_code ec;
  fs::remove(path_, ec);
}

namespace {

core::Error unreadable(const core::Error& cause) {
  // The reader names the file; clients never see the state directory's file names.
  return core::make_error(cause.code == core::ErrorCode::kCancelled ? cause.code : core::ErrorCode::kCorruptData,
                          cause.code == core::ErrorCode::kCancelled ? "cancelled"
                                                                    : "the new channel's file cannot be read back");
}

// The bytes of the levels `base` keeps (its first kept level and every coarser one) for one
// channel of `type`: the open pass given this bound keeps exactly those levels.
std::size_t kept_levels_bytes(const core::Timepoint& base, core::DataType type) {
  const auto first = std::find_if(base.levels.begin(), base.levels.end(), [](const auto& l) { return !l.empty(); });
  if (first == base.levels.end() || base.channels.empty()) return 0;
  const core::Volume& front = *base.channels.front();
  const auto plan = core::plan_level_chain(front.dims(), front.spacing_um(), type, 1,
                                           std::numeric_limits<std::size_t>::max() / 2);
  std::size_t bytes = 0;
  for (std::size_t l = static_cast<std::size_t>(first - base.levels.begin()) + 1; l < plan.dims.size(); ++l) {
    const glm::ivec3 d = plan.dims[l];
    bytes += static_cast<std::size_t>(d.x) * static_cast<std::size_t>(d.y) * static_cast<std::size_t>(d.z) *
             core::bytes_per_voxel(type);
  }
  return bytes;
}

}  // namespace

core::Result<DerivedChannel> open_streamed_derived_channel(const fs::path& path, const core::Timepoint& base,
                                                           io::ReadProgress* progress) {
  if (base.channels.empty()) return core::make_error(core::ErrorCode::kInvalidArgument, "the dataset has no channels");
  const core::Volume& front = *base.channels.front();
  io::OpenOptions header_only;
  header_only.read_first_timepoint = false;
  auto described = io::open_dataset(path.string(), header_only);
  if (!described) return unreadable(described.error());
  const core::DatasetInfo info = (*described)->info();
  if (info.channel_count != 1 || info.timepoint_count != 1 || info.dims != front.dims()) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "the stored channel does not match the dataset");
  }
  // Streamed whatever its size (its operands were), with the levels the dataset's channels have.
  const std::uint64_t bytes = info.bytes_per_timepoint();
  io::OpenOptions streamed;
  streamed.stream_above_bytes = static_cast<std::size_t>(std::max<std::uint64_t>(bytes, 2) - 1);
  streamed.streamed_levels_bytes = kept_levels_bytes(base, info.type);
  auto opened = io::open_dataset(path.string(), streamed, progress);  // reads it once: the open pass
  if (!opened) return unreadable(opened.error());
  auto timepoint = (*opened)->timepoint(0);
  if (!timepoint) return unreadable(timepoint.error());
  const core::Timepoint& read = **timepoint;
  if (read.channels.size() != 1 || !read.channels.front()->is_streamed()) {
    return core::make_error(core::ErrorCode::kInternal, "the new channel was not opened streamed");
  }
  DerivedChannel out;
  out.volume = read.channels.front();
  // Entry l of the dataset's levels is kept only where the new channel has it too (grow_timepoint).
  out.levels.resize(base.levels.size());
  for (std::size_t l = 0; l < read.levels.size() && l < out.levels.size(); ++l) {
    if (!read.levels[l].empty()) out.levels[l] = read.levels[l].front();
  }
  return out;
}

std::shared_ptr<const core::Timepoint> grow_timepoint(const core::Timepoint& base, const DerivedChannel& channel) {
  auto grown = std::make_shared<core::Timepoint>();
  grown->index = base.index;
  grown->channels = base.channels;
  grown->channels.push_back(channel.volume);
  bool any = false;
  grown->levels.resize(base.levels.size());
  for (std::size_t l = 0; l < base.levels.size(); ++l) {
    const auto& level = base.levels[l];
    const bool kept = !level.empty() && level.size() == base.channels.size() && l < channel.levels.size() &&
                      channel.levels[l] && channel.levels[l]->dims() == level.front()->dims();
    if (!kept) continue;  // an empty entry: a level not kept (the renderer skips to the next)
    grown->levels[l] = level;
    grown->levels[l].push_back(channel.levels[l]);
    any = true;
  }
  if (!any) grown->levels.clear();  // no level for every channel: the renderer makes its own
  return grown;
}

core::Result<std::shared_ptr<const core::Timepoint>> apply_derived_recipes(
    std::shared_ptr<const core::Timepoint> partial, const std::vector<DerivedRecipe>& recipes, int dataset_channels) {
  if (!partial) return core::make_error(core::ErrorCode::kInternal, "no timepoint to complete");
  const auto made = static_cast<int>(partial->channels.size()) - dataset_channels;
  if (made < 0 || made > static_cast<int>(recipes.size())) {
    return core::make_error(core::ErrorCode::kInternal, "the timepoint does not match the dataset's channels");
  }
  for (auto k = static_cast<std::size_t>(made); k < recipes.size(); ++k) {
    auto volume = recipes[k](*partial);
    if (!volume) return volume.error();
    partial = grow_timepoint(*partial, DerivedChannel{std::make_shared<const core::Volume>(std::move(*volume)), {}, nullptr});
  }
  return partial;
}

namespace {

class DerivedSeriesSource final : public core::TimepointSource {
 public:
  DerivedSeriesSource(TimepointReader read_base, std::vector<DerivedRecipe> recipes, int dataset_channels)
      : read_base_(std::move(read_base)), recipes_(std::move(recipes)), dataset_channels_(dataset_channels) {}
  core::Result<std::shared_ptr<const core::Timepoint>> read(int t) override {
    auto base = read_base_(t);
    if (!base) return base.error();
    return apply_derived_recipes(std::move(*base), recipes_, dataset_channels_);
  }

 private:
  const TimepointReader read_base_;
  const std::vector<DerivedRecipe> recipes_;  // immutable: read from any thread
  const int dataset_channels_;
};

}  // namespace

std::shared_ptr<core::Dataset> make_derived_series(core::DatasetInfo info, TimepointReader read_base,
                                                   std::vector<DerivedRecipe> recipes, int dataset_channels) {
  return std::make_shared<core::Dataset>(
      std::move(info), std::make_unique<DerivedSeriesSource>(std::move(read_base), std::move(recipes), dataset_channels));
}

}  // namespace fluocast::session
