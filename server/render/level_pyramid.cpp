#include "render/level_pyramid.hpp"

#include "core/streamed_volume.hpp"
#include "render/streamed_pyramid.hpp"

#include <algorithm>
#include <cmath>
#include <optional>

#include <glm/common.hpp>
#include <glm/vector_relational.hpp>

#include "core/camera.hpp"
#include "core/level_chain.hpp"

namespace fluocast::render {

// The chain itself lives in core (core/level_chain.hpp), shared with the readers' open pass.
glm::ivec3 pyramid_factors(glm::dvec3 voxel_um, glm::ivec3 dims) { return core::pyramid_factors(voxel_um, dims); }

std::shared_ptr<core::Volume> downsample(const core::Volume& volume, glm::ivec3 factor) {
  return core::downsample_volume(volume, factor);
}

namespace {

// Per-axis factors for the level below `above`, or none when `above` is the last level.
std::optional<glm::ivec3> next_factor(const core::Timepoint& above, int min_side) {
  const core::Volume& first = *above.channels.front();
  const glm::ivec3 d = first.dims();
  if (std::max({d.x, d.y, d.z}) <= min_side) return std::nullopt;
  const glm::ivec3 factor = pyramid_factors(first.spacing_um(), d);
  if (factor == glm::ivec3(1)) return std::nullopt;
  return factor;
}

}  // namespace

std::shared_ptr<LevelPyramid> build_pyramid(std::shared_ptr<const core::Timepoint> base, int min_side, int max_levels,
                                            const std::function<void(const LevelPyramid&)>& on_level) {
  auto pyramid = std::make_shared<LevelPyramid>();
  pyramid->levels.push_back(base);
  if (!base || base->channels.empty()) return pyramid;
  // Streamed channels (larger than the host budget) have no voxels in memory to average: their
  // levels come from the file (pyramid_from_file) or build_streamed_pyramid (PyramidBuilder).
  if (core::any_streamed(*base)) return pyramid;
  std::optional<glm::ivec3> factor = next_factor(*base, min_side);
  while (factor && static_cast<int>(pyramid->levels.size()) < max_levels) {
    const core::Timepoint& above = *pyramid->levels.back();
    auto level = std::make_shared<core::Timepoint>();
    level->index = base->index;
    for (const auto& channel : above.channels) level->channels.push_back(downsample(*channel, *factor));
    factor = next_factor(*level, min_side);
    pyramid->levels.push_back(std::move(level));
    if (on_level && factor && static_cast<int>(pyramid->levels.size()) < max_levels) {
      pyramid->complete = false;
      on_level(*pyramid);
      pyramid->complete = true;
    }
  }
  return pyramid;
}

std::shared_ptr<LevelPyramid> pyramid_from_file(const std::shared_ptr<const core::Timepoint>& base) {
  if (!base || base->levels.empty()) return nullptr;
  auto pyramid = std::make_shared<LevelPyramid>();
  pyramid->from_file = true;
  pyramid->levels.push_back(base);
  const glm::dvec3 extent = glm::dvec3(base->channels.front()->dims()) * base->channels.front()->spacing_um();
  bool gaps = false;
  for (const auto& channels : base->levels) {
    if (channels.empty()) {  // a level the reader's open pass did not keep (over its bound)
      pyramid->levels.push_back(nullptr);
      gaps = true;
      continue;
    }
    if (channels.size() != base->channels.size() || !channels.front()) break;
    auto level = std::make_shared<core::Timepoint>();
    level->index = base->index;
    level->channels = channels;
    // Levels are drawn over the base box (make_level_frame_setup), so a level whose box differs
    // by more than one of its voxels (floor-rounded odd sizes) is not a level of this image.
    const bool same_box = std::all_of(channels.begin(), channels.end(), [&](const auto& c) {
      const glm::dvec3 diff = glm::abs(glm::dvec3(c->dims()) * c->spacing_um() - extent);
      return c->dims() == channels.front()->dims() && !glm::any(glm::greaterThan(diff, c->spacing_um() * 1.0001));
    });
    if (!same_box) break;
    pyramid->levels.push_back(std::move(level));
  }
  while (pyramid->levels.size() > 1 && !pyramid->levels.back()) pyramid->levels.pop_back();
  // Levels not kept still have a voxel size (level_for_footprint skips past them): the 2x chain's.
  if (gaps) {
    const core::Volume& front = *base->channels.front();
    pyramid->voxel_um = core::plan_level_chain(front.dims(), front.spacing_um(), front.type(), 1, 0).spacing;
    pyramid->voxel_um.resize(pyramid->levels.size(), pyramid->voxel_um.empty() ? glm::dvec3(1.0) : pyramid->voxel_um.back());
  }
  return pyramid;
}

int level_for_footprint(const LevelPyramid& pyramid, const core::Camera& camera, int height) {
  if (height <= 0 || pyramid.levels.size() < 2) return 0;
  const double pixel_um = core::view_height_at_target(camera) / static_cast<double>(height);
  int chosen = 0;
  for (std::size_t l = 1; l < pyramid.levels.size(); ++l) {
    // The box is the same at every level: its voxel is extent / dims.
    glm::dvec3 voxel;
    if (l < pyramid.voxel_um.size()) {
      voxel = pyramid.voxel_um[l];
    } else if (pyramid.levels[l]) {
      voxel = pyramid.levels[l]->channels.front()->spacing_um();
    } else {
      continue;  // not kept, size unknown
    }
    if (std::min({voxel.x, voxel.y, voxel.z}) <= pixel_um * 1.0001) chosen = static_cast<int>(l);
  }
  // A level that was not kept: the next coarser kept one, else the base.
  while (chosen > 0 && !pyramid.levels[static_cast<std::size_t>(chosen)]) {
    ++chosen;
    if (chosen >= static_cast<int>(pyramid.levels.size())) return 0;
  }
  return chosen;
}

core::Result<FrameSetup> make_level_frame_setup(const FrameSetup& base, const core::Timepoint& level,
                                                const core::Scene& scene, int width, int height) {
  auto f = make_frame_setup(&level, scene, width, height);
  if (!f) return f;
  if (f->cast_channels.size() != base.cast_channels.size()) {
    return core::make_error(core::ErrorCode::kInternal, "a resolution level differs in channels from its base");
  }
  // Same box (levels are drawn over the base's, whatever rounding their sizes had) and clipping.
  f->extent = base.extent;
  f->box_lo = base.box_lo;
  f->box_hi = base.box_hi;
  f->clip_lo = base.clip_lo;
  f->clip_hi = base.clip_hi;
  f->spacing = base.extent / glm::vec3(f->dims);
  // Opacity per µm of the base: the reference step stays one voxel of the base's finest axis.
  f->step_ratio = f->step_um / (base.step_um / base.step_ratio);
  // Intensities normalized like the base (averaging lowers a level's maximum).
  for (std::size_t i = 0; i < base.channel_block.size(); ++i) {
    GpuChannelTf tf = f->channel_block[i];
    tf.color_scale[3] = base.channel_block[i].color_scale[3];
    f->channel_block.set(i, tf);
  }
  return f;
}

PyramidBuilder::PyramidBuilder(std::size_t max_pyramids, StreamedPyramidOptions streamed)
    : max_pyramids_(std::max<std::size_t>(max_pyramids, 1)), streamed_(streamed) {
  thread_ = std::thread([this] { run(); });
}

PyramidBuilder::~PyramidBuilder() {
  stopping_.store(true);
  {
    std::lock_guard lock(mutex_);
    stop_ = true;
  }
  wake_.notify_all();
  thread_.join();
}

std::uint64_t PyramidBuilder::built() const {
  std::lock_guard lock(mutex_);
  return built_;
}

std::uint64_t PyramidBuilder::cancelled() const {
  std::lock_guard lock(mutex_);
  return cancelled_;
}

std::size_t PyramidBuilder::streamed_bytes() const {
  std::lock_guard lock(mutex_);
  std::size_t bytes = 0;
  for (const auto& [key, entry] : done_) bytes += entry.streamed_bytes;
  return bytes;
}

void PyramidBuilder::store(const std::shared_ptr<const core::Timepoint>& base, std::shared_ptr<const LevelPyramid> pyramid,
                           std::size_t streamed_bytes) {
  // Caller holds mutex_.
  std::erase_if(done_, [](const auto& e) { return e.second.base.expired(); });
  done_.erase(base.get());  // replaced (a streamed pyramid's bytes are counted once)
  while (done_.size() >= max_pyramids_) {
    auto oldest = std::min_element(done_.begin(), done_.end(),
                                   [](const auto& a, const auto& b) { return a.second.last_use < b.second.last_use; });
    done_.erase(oldest);
  }
  // Levels built from streamed timepoints share one bound: the least recently used go first.
  if (streamed_bytes > 0) {
    const auto held = [this] {
      std::size_t bytes = 0;
      for (const auto& [key, entry] : done_) bytes += entry.streamed_bytes;
      return bytes;
    };
    while (held() + streamed_bytes > streamed_.kept_bytes) {
      auto oldest = done_.end();
      for (auto it = done_.begin(); it != done_.end(); ++it) {
        if (it->second.streamed_bytes > 0 && (oldest == done_.end() || it->second.last_use < oldest->second.last_use)) oldest = it;
      }
      if (oldest == done_.end()) break;
      done_.erase(oldest);
    }
  }
  // The stored copy must not keep the base alive (levels[0] is the base): the entry holds the base
  // weakly and goes once the base does; callers get levels >= 1 only from find_or_request().
  if (pyramid && !pyramid->levels.empty() && pyramid->levels.front()) {
    auto coarse_only = std::make_shared<LevelPyramid>(*pyramid);
    coarse_only->levels.front().reset();
    pyramid = std::move(coarse_only);
  }
  done_[base.get()] = Entry{base, std::move(pyramid), ++clock_, streamed_bytes};
}

std::shared_ptr<const LevelPyramid> PyramidBuilder::find_or_request(const std::shared_ptr<const core::Timepoint>& base) {
  if (!base) return nullptr;
  std::lock_guard lock(mutex_);
  // Pyramids of timepoints that are gone go at once (at most max_pyramids_ entries to look at),
  // so their coarse levels do not outlive the host cache's choice to drop the timepoint.
  std::erase_if(done_, [](const auto& e) { return e.second.base.expired(); });
  if (auto it = done_.find(base.get()); it != done_.end()) {
    if (it->second.base.lock() == base) {
      it->second.last_use = ++clock_;
      return it->second.pyramid;
    }
    done_.erase(it);
  }
  if (auto file = pyramid_from_file(base)) {
    store(base, file);
    return done_[base.get()].pyramid;
  }
  if (building_ != base.get() && pending_.lock() != base) {
    pending_ = base;
    wake_.notify_one();
  }
  return nullptr;
}

void PyramidBuilder::run() {
  std::unique_lock lock(mutex_);
  while (true) {
    wake_.wait(lock, [this] { return stop_ || !pending_.expired(); });
    if (stop_) return;
    std::shared_ptr<const core::Timepoint> base = pending_.lock();
    pending_.reset();
    if (!base) continue;
    building_ = base.get();
    lock.unlock();
    if (core::any_streamed(*base)) {
      build_streamed(std::move(base));
      lock.lock();
      building_ = nullptr;
      continue;
    }
    // Each finished level is published at once (the base is alive: `base` holds it meanwhile).
    auto publish = [this, &base](const LevelPyramid& so_far) {
      std::lock_guard publish_lock(mutex_);
      store(base, std::make_shared<LevelPyramid>(so_far));
    };
    std::shared_ptr<const LevelPyramid> pyramid = build_pyramid(base, 32, 8, publish);
    lock.lock();
    building_ = nullptr;
    ++built_;
    store(base, std::move(pyramid));
  }
}

void PyramidBuilder::build_streamed(std::shared_ptr<const core::Timepoint> base) {
  // The build holds the channels (their sources), never the timepoint: once the host cache and the
  // sessions drop it, the next box sees it gone and the build stops.
  std::weak_ptr<const core::Timepoint> weak = base;
  core::Timepoint channels;
  channels.index = base->index;
  channels.channels = base->channels;
  base.reset();
  const auto cancelled = [this, &weak] { return stopping_.load() || weak.expired(); };
  StreamedPyramidStats stats;
  const auto publish = [this, &weak, &stats](const LevelPyramid& so_far) {
    auto alive = weak.lock();
    if (!alive) return;
    std::lock_guard lock(mutex_);
    store(alive, std::make_shared<LevelPyramid>(so_far), stats.kept_bytes);
  };
  auto built = build_streamed_pyramid(channels, streamed_, cancelled, &stats, publish);
  auto alive = weak.lock();
  std::lock_guard lock(mutex_);
  if (!alive || (!built && built.error().code == core::ErrorCode::kCancelled)) {
    ++cancelled_;
    return;
  }
  ++built_;
  // A failed read leaves the base alone (interactive frames draw level 0; the frame that reads
  // the broken brick reports it) instead of rebuilding on every request.
  if (!built) {
    auto base_only = std::make_shared<LevelPyramid>();
    base_only->levels.push_back(nullptr);
    store(alive, std::move(base_only));
    return;
  }
  store(alive, std::move(built.value()), stats.kept_bytes);
}

}  // namespace fluocast::render
