#pragma once
// The GL side of occupancy grids (occupancy_grid.hpp stays GL-free for its CPU tests): one R8UI
// cell per texel, read with texelFetch by the ray casters' skipping variants, and the cache of the
// grids of the last few skipping passes.
#include <array>
#include <cstdint>

#include <glm/vec3.hpp>

#include "gpu/gl_objects.hpp"
#include "render/occupancy_grid.hpp"

namespace fluocast::render {

// Uploads `grid` into `texture`, (re)creating it when its size `texture_dims` differs; GL thread.
inline void upload_occupancy_texture(gpu::Texture& texture, glm::ivec3& texture_dims, const OccupancyGrid& grid) {
  const glm::ivec3 dims = grid.dims;
  if (!texture || texture_dims != dims) {
    texture = gpu::Texture::create(GL_TEXTURE_3D);
    glTextureStorage3D(texture.id(), 1, GL_R8UI, dims.x, dims.y, dims.z);
    // Integer textures are incomplete (read as 0) with the default linear filters.
    glTextureParameteri(texture.id(), GL_TEXTURE_MIN_FILTER, GL_NEAREST);
    glTextureParameteri(texture.id(), GL_TEXTURE_MAG_FILTER, GL_NEAREST);
    texture_dims = dims;
  }
  glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
  glTextureSubImage3D(texture.id(), 0, 0, 0, 0, dims.x, dims.y, dims.z, GL_RED_INTEGER, GL_UNSIGNED_BYTE,
                      grid.cells.data());
}

// The grids of the last few skipping passes, each with what it was built from (OccupancyInputs).
// A frame whose passes repeat the previous frame's (the camera moved; a colour or a 2D tone
// changed) derives no cell and uploads no texture. One entry per pass of a frame: composite and
// layered modes cast one pass per channel, plus the overlay pass. GL thread.
class OccupancyCache {
 public:
  struct Entry {
    OccupancyInputs inputs;  // count 0: empty
    OccupancyGrid grid;
    bool skip = false;      // the pass's decision over this grid (SkipRule)
    bool uploaded = false;  // `texture` holds `grid`
    gpu::Texture texture;
    glm::ivec3 texture_dims{0};
    std::uint64_t last_use = 0;
  };

  // The entry built from `inputs` (counted as a reuse), or null.
  Entry* find(const OccupancyInputs& inputs) {
    for (Entry& e : entries_) {
      if (e.inputs.count > 0 && inputs.reusable_as(e.inputs)) {
        e.last_use = ++clock_;
        ++counts_.reuses;
        return &e;
      }
    }
    return nullptr;
  }
  // The least recently used entry, emptied, to build `inputs` into (counted as a build); the
  // caller fills its grid and decision. Its texture is kept for the next upload of that size.
  Entry& rebuild(const OccupancyInputs& inputs) {
    Entry* oldest = &entries_[0];
    for (Entry& e : entries_) {
      if (e.last_use < oldest->last_use) oldest = &e;
    }
    oldest->inputs = inputs;
    oldest->skip = false;
    oldest->uploaded = false;
    oldest->last_use = ++clock_;
    ++counts_.builds;
    return *oldest;
  }
  // Binds the entry's grid on texture `unit`, uploading it the first time.
  static void bind(Entry& e, GLuint unit) {
    if (!e.uploaded) {
      upload_occupancy_texture(e.texture, e.texture_dims, e.grid);
      e.uploaded = true;
    }
    glBindTextureUnit(unit, e.texture.id());
  }
  const OccupancyCounts& counts() const { return counts_; }

 private:
  static constexpr int kEntries = 4;  // a three-channel composite frame and its overlay pass
  std::array<Entry, kEntries> entries_;
  std::uint64_t clock_ = 0;
  OccupancyCounts counts_;
};

}  // namespace fluocast::render
