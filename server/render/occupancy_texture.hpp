#pragma once
// The GL side of an occupancy grid (occupancy_grid.hpp stays GL-free for its CPU tests): one
// R8UI cell per texel, read with texelFetch by the ray casters' skipping variants.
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

}  // namespace fluocast::render
