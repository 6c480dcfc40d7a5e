#include "segment/seed_growth.hpp"

#include <charconv>
#include <string>

namespace fluocast::segment {

core::Result<glm::ivec3> parse_seed(std::string_view text) {
  glm::ivec3 seed{0};
  const char* p = text.data();
  const char* end = text.data() + text.size();
  for (int axis = 0; axis < 3; ++axis) {
    auto [next, ec] = std::from_chars(p, end, seed[axis]);
    if (ec != std::errc() || next == p || seed[axis] < 0) {
      return core::make_error(core::ErrorCode::kInvalidArgument, "seed must be x,y,z voxel coordinates (integers >= 0)");
    }
    p = next;
    if (axis < 2) {
      if (p == end || *p != ',') {
        return core::make_error(core::ErrorCode::kInvalidArgument, "seed must be x,y,z voxel coordinates (integers >= 0)");
      }
      ++p;
    }
  }
  if (p != end) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "seed must be x,y,z voxel coordinates (integers >= 0)");
  }
  return seed;
}

core::Result<SeedGrowthOutcome> grow_selection_from_seeds(const core::Volume& channel, const core::ChannelParams& tf,
                                                          const SeedGrowthRequest& request,
                                                          gpu::ShaderLibrary& shaders) {
  auto engine = BrushEngine::create(shaders);
  if (!engine) return engine.error();
  auto texture = ChannelTexture::upload(channel);
  if (!texture) return texture.error();
  auto mask = MaskVolume::create(texture->frame());
  if (!mask) return mask.error();
  auto job = (*engine)->begin_seed_growth(*mask, *texture, tf, request);
  if (!job) return job.error();
  while (!job->done()) {
    if (auto p = job->run(64); !p) return p.error();
  }
  auto result = job->finish(&channel);
  if (!result) return result.error();
  auto binary = binarize_mask(mask->host());
  if (!binary) return binary.error();
  return SeedGrowthOutcome{std::move(*binary), *result};
}

}  // namespace fluocast::segment
