#include "core/level_chain.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <type_traits>

#include <glm/common.hpp>
#include <glm/vector_relational.hpp>

namespace fluocast::core {

namespace {

std::size_t voxels(glm::ivec3 d) {
  return static_cast<std::size_t>(d.x) * static_cast<std::size_t>(d.y) * static_cast<std::size_t>(d.z);
}

template <typename T>
void average_blocks(const Volume& in, Volume& out, glm::ivec3 factor) {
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

glm::ivec3 pyramid_factors(glm::dvec3 voxel_um, glm::ivec3 dims) {
  const double finest = std::min({voxel_um.x, voxel_um.y, voxel_um.z});
  glm::ivec3 f(1);
  for (int a = 0; a < 3; ++a) {
    if (dims[a] > 1 && voxel_um[a] < 2.0 * finest) f[a] = 2;
  }
  return f;
}

std::shared_ptr<Volume> downsample_volume(const Volume& volume, glm::ivec3 factor) {
  if (volume.is_streamed()) return nullptr;
  const glm::ivec3 dims = (volume.dims() + factor - 1) / factor;
  const glm::dvec3 extent = glm::dvec3(volume.dims()) * volume.spacing_um();
  auto out = std::make_shared<Volume>(dims, volume.type(), extent / glm::dvec3(dims));
  out->set_significant_bits(volume.significant_bits());
  switch (volume.type()) {
    case DataType::kU8: average_blocks<std::uint8_t>(volume, *out, factor); break;
    case DataType::kU16: average_blocks<std::uint16_t>(volume, *out, factor); break;
    case DataType::kF32: average_blocks<float>(volume, *out, factor); break;
  }
  out->compute_range();
  return out;
}

LevelChainPlan plan_level_chain(glm::ivec3 dims, glm::dvec3 spacing_um, DataType type, int channels,
                                std::size_t kept_bytes, int min_side, int max_levels) {
  LevelChainPlan plan;
  plan.dims.push_back(dims);
  plan.spacing.push_back(spacing_um);
  plan.factors.push_back(glm::ivec3(1));
  // The same chain as build_pyramid (its next_factor, downsample's dims and spacing), without data.
  while (static_cast<int>(plan.dims.size()) < max_levels) {
    const glm::ivec3 d = plan.dims.back();
    if (std::max({d.x, d.y, d.z}) <= min_side) break;
    const glm::ivec3 f = pyramid_factors(plan.spacing.back(), d);
    if (f == glm::ivec3(1)) break;
    const glm::ivec3 next = (d + f - 1) / f;
    const glm::dvec3 extent = glm::dvec3(d) * plan.spacing.back();
    plan.dims.push_back(next);
    plan.spacing.push_back(extent / glm::dvec3(next));
    plan.factors.push_back(f);
  }
  const std::size_t level_unit = bytes_per_voxel(type) * static_cast<std::size_t>(std::max(channels, 1));
  std::size_t suffix = 0;
  for (int l = static_cast<int>(plan.dims.size()) - 1; l >= 1; --l) {
    suffix += voxels(plan.dims[static_cast<std::size_t>(l)]) * level_unit;
    if (suffix > kept_bytes) break;
    plan.first_kept = l;
    plan.kept_bytes = suffix;
  }
  for (int l = 1; l <= plan.first_kept; ++l) plan.block *= plan.factors[static_cast<std::size_t>(l)];
  return plan;
}

ChannelLevelBuilder::ChannelLevelBuilder(const LevelChainPlan& plan, DataType type) : plan_(plan) {
  const auto kept = static_cast<std::size_t>(std::max(plan_.first_kept, 1));
  kept_ = std::make_shared<Volume>(plan_.dims.at(kept), type, plan_.spacing.at(kept));
}

std::size_t ChannelLevelBuilder::add_box(glm::ivec3 origin, const Volume& box) {
  const auto kept = static_cast<std::size_t>(plan_.first_kept);
  std::size_t working = 0;
  std::shared_ptr<Volume> averaged;
  const Volume* current = &box;
  for (std::size_t l = 1; l <= kept; ++l) {
    averaged = downsample_volume(*current, plan_.factors[l]);
    working += averaged->byte_size();
    current = averaged.get();
  }
  const std::size_t bpv = bytes_per_voxel(box.type());
  const glm::ivec3 at = origin / plan_.block;
  const glm::ivec3 d = current->dims();
  const std::size_t row = static_cast<std::size_t>(d.x) * bpv;
  for (int z = 0; z < d.z; ++z)
    for (int y = 0; y < d.y; ++y) {
      std::memcpy(kept_->bytes().data() + kept_->index(at.x, at.y + y, at.z + z) * bpv,
                  current->bytes().data() + current->index(0, y, z) * bpv, row);
    }
  return working;
}

std::vector<std::shared_ptr<Volume>> ChannelLevelBuilder::finish(int significant_bits) {
  std::vector<std::shared_ptr<Volume>> levels(plan_.dims.size());
  const auto kept = static_cast<std::size_t>(plan_.first_kept);
  kept_->set_significant_bits(significant_bits);
  kept_->compute_range();
  levels[kept] = std::move(kept_);
  // Coarser levels from the kept one, in memory, exactly as build_pyramid makes them.
  for (std::size_t l = kept + 1; l < plan_.dims.size(); ++l) levels[l] = downsample_volume(*levels[l - 1], plan_.factors[l]);
  return levels;
}

}  // namespace fluocast::core
