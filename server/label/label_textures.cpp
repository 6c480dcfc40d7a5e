#include "label/label_textures.hpp"

#include <algorithm>
#include <vector>

namespace fluocast::label {

namespace {

std::vector<std::uint8_t> rgba_of(std::span<const Rgb8> lookup) {
  std::vector<std::uint8_t> rgba(std::max<std::size_t>(lookup.size(), 1) * 4, 0);
  for (std::size_t i = 1; i < lookup.size(); ++i) {  // entry 0 (background) stays black
    rgba[4 * i + 0] = lookup[i].r;
    rgba[4 * i + 1] = lookup[i].g;
    rgba[4 * i + 2] = lookup[i].b;
    rgba[4 * i + 3] = 255;
  }
  return rgba;
}

core::Error gl_failed(const char* what, GLenum err) {
  return core::make_error(core::ErrorCode::kGpu, std::string(what) + " (GL error " + std::to_string(err) + ")");
}

core::Status check_colors(std::span<const Rgb8> lookup) {
  GLint max_texels = 0;
  glGetIntegerv(GL_MAX_TEXTURE_BUFFER_SIZE, &max_texels);
  if (lookup.size() > static_cast<std::size_t>(std::max(max_texels, 1))) {
    return core::make_error(core::ErrorCode::kResourceExhausted, "too many labels for the GPU's colour buffer");
  }
  return {};
}

// The checks both uploads share: valid IDs, each with a colour, and a colour buffer the GPU holds.
core::Status check_labels(const LabelVolume& labels, std::span<const Rgb8> lookup) {
  if (auto s = validate(labels); !s) return s;
  if (auto s = check_colors(lookup); !s) return s;
  for (std::uint32_t id : labels.ids) {
    if (id >= lookup.size() && id != 0) {
      return core::make_error(core::ErrorCode::kInvalidArgument, "a label ID has no colour (use compact IDs)");
    }
  }
  return {};
}

}  // namespace

core::Result<LabelTextures> LabelTextures::upload_colors(const LabelVolume& labels, std::span<const Rgb8> lookup) {
  if (auto s = check_labels(labels, lookup); !s) return s.error();
  LabelTextures t;
  t.dims_ = labels.dims;
  t.colors_ = gpu::Buffer::create();
  t.colors_view_ = gpu::Texture::create(GL_TEXTURE_BUFFER);
  if (auto s = t.set_colors(lookup); !s) return s.error();
  return t;
}

core::Result<LabelTextures> LabelTextures::upload_colors(glm::ivec3 dims, std::span<const Rgb8> lookup) {
  if (auto s = check_colors(lookup); !s) return s.error();
  LabelTextures t;
  t.dims_ = dims;
  t.colors_ = gpu::Buffer::create();
  t.colors_view_ = gpu::Texture::create(GL_TEXTURE_BUFFER);
  if (auto s = t.set_colors(lookup); !s) return s.error();
  return t;
}

core::Result<LabelTextures> LabelTextures::upload(const LabelVolume& labels, std::span<const Rgb8> lookup) {
  if (auto s = check_labels(labels, lookup); !s) return s.error();
  GLint max_3d = 0;
  glGetIntegerv(GL_MAX_3D_TEXTURE_SIZE, &max_3d);
  const glm::ivec3 d = labels.dims;
  if (d.x > max_3d || d.y > max_3d || d.z > max_3d) {
    return core::make_error(core::ErrorCode::kResourceExhausted, "the label volume exceeds the GPU's 3D texture size");
  }
  LabelTextures t;
  t.dims_ = d;
  t.ids_ = gpu::Texture::create(GL_TEXTURE_3D);
  glTextureStorage3D(t.ids_.id(), 1, GL_R32UI, d.x, d.y, d.z);
  glTextureParameteri(t.ids_.id(), GL_TEXTURE_MIN_FILTER, GL_NEAREST);
  glTextureParameteri(t.ids_.id(), GL_TEXTURE_MAG_FILTER, GL_NEAREST);
  glPixelStorei(GL_UNPACK_ALIGNMENT, 4);
  glTextureSubImage3D(t.ids_.id(), 0, 0, 0, 0, d.x, d.y, d.z, GL_RED_INTEGER, GL_UNSIGNED_INT, labels.ids.data());
  t.colors_ = gpu::Buffer::create();
  t.colors_view_ = gpu::Texture::create(GL_TEXTURE_BUFFER);
  if (const GLenum err = gpu::take_gl_error(); err != GL_NO_ERROR) return gl_failed("uploading labels failed", err);
  if (auto s = t.set_colors(lookup); !s) return s.error();
  return t;
}

core::Status LabelTextures::set_colors(std::span<const Rgb8> lookup) {
  const std::vector<std::uint8_t> rgba = rgba_of(lookup);
  if (color_count_ != 0 && rgba.size() / 4 != color_count_) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "the colour table changed size");
  }
  if (color_count_ == 0) {
    glNamedBufferStorage(colors_.id(), static_cast<GLsizeiptr>(rgba.size()), rgba.data(), GL_DYNAMIC_STORAGE_BIT);
    glTextureBuffer(colors_view_.id(), GL_RGBA8, colors_.id());
    color_count_ = rgba.size() / 4;
  } else {
    glNamedBufferSubData(colors_.id(), 0, static_cast<GLsizeiptr>(rgba.size()), rgba.data());
  }
  if (const GLenum err = gpu::take_gl_error(); err != GL_NO_ERROR) return gl_failed("uploading label colours failed", err);
  return {};
}

}  // namespace fluocast::label
