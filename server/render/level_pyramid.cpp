#include "render/level_pyramid.hpp"

#include "core/streamed_volume.hpp"
#include "render/streamed_pyramid.hpp"

#include <algorithm>
#include <cmath>
#include <optional>

#include <glm/common.hpp>
#include <glm/vector_relational.hpp>

#include "core/camera.hpp"

namespace fluocast::render {

glm::ivec3 pyramid_factors(glm::dvec3 voxel_um, glm::ivec3 dims) {
  const double finest = std::min({voxel_um.x, voxel_um.y, voxel_um.z});
  glm::ivec3 f(1);
  for (int a = 0; a < 3; ++a) {
    // Halve an axis unless its voxel is already at least twice the finest one (anisotropy).
    if (dims[a] > 1 && voxel_um[a] < 2.0 * finest) f[a] = 2;
  }
  return f;
}

namespace {

template <typename T>
void average_blocks(const core::Volume& in, core::Volume& out, glm::ivec3 factor) {
  const auto src = in.as<const T>();
  auto dst = out.as<T>();
  const glm::ivec3 d = in.dims(), o = out.dims();
  for (int z = 0; z < o.z; ++z) {
    const int z0 = z * factor.z, z1 = std::min(z0 + factor.z, d.z);
    for (int y = 0; y < o.y; ++y) {
      const int y0 = y * factor.y, y1 = std::min(y0 + factor.y, d.y);
      for (int x = 0; x < o.x; ++x) {
        const int x0 = x * factor.x, x1 = std::min(x0 + factor.x, d.x);
        double sum = 0.0;
        int n = 0;
        for (int zz = z0; zz < z1; ++zz)
          for (int yy = y0; yy < y1; ++yy)
            for (int xx = x0; xx < x1; ++xx) {
              const double v = static_cast<double>(src[in.index(xx, yy, zz)]);
              if constexpr (std::is_floating_point_v<T>) {
                if (!std::isfinite(v)) continue;  // as the GPU path: non-finite values carry no signal
              }
              sum += v;
              ++n;
            }
        const double mean = n > 0 ? sum / n : 0.0;
        if constexpr (std::is_floating_point_v<T>) {
          dst[out.index(x, y, z)] = static_cast<T>(mean);
        } else {
          dst[out.index(x, y, z)] = static_cast<T>(std::lround(mean));
        }
      }
    }
  }
}

}  // namespace

std::shared_ptr<core::Volume> downsample(const core::Volume& volume, glm::ivec3 factor) {
  if (volume.is_streamed()) return nullptr;  // no voxels in memory (see build_pyramid)
  const glm::ivec3 dims = (volume.dims() + factor - 1) / factor;
  const glm::dvec3 extent = glm::dvec3(volume.dims()) * volume.spacing_um();
  auto out = std::make_shared<core::Volume>(dims, volume.type(), extent / glm::dvec3(dims));
  out->set_significant_bits(volume.significant_bits());
  switch (volume.type()) {
    case core::DataType::kU8: average_blocks<std::uint8_t>(volume, *out, factor); break;
    case core::DataType::kU16: average_blocks<std::uint16_t>(volume, *out, factor); break;
    case core::DataType::kF32: average_blocks<float>(volume, *out, factor); break;
  }
  out->compute_range();
  return out;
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
  for (const auto& channels : base->levels) {
    if (channels.size() != base->channels.size() || channels.empty() || !channels.front()) break;
    auto level = std::make_shared<core::Timepoint>();
    level->index = base->index;
    level->channels = channels;
    // Levels are drawn over the base box (make_level_frame_setup), so a level whose box differs
    // by more than one of its voxels (floor-rounded odd sizes) is not a level of this image.
    for (const auto& c : channels) {
      if (c->dims() != channels.front()->dims()) return pyramid;
      const glm::dvec3 diff = glm::abs(glm::dvec3(c->dims()) * c->spacing_um() - extent);
      if (glm::any(glm::greaterThan(diff, c->spacing_um() * 1.0001))) return pyramid;
    }
    pyramid->levels.push_back(std::move(level));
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
