#include "segment/gpu_volumes.hpp"

#include <algorithm>
#include <string>

#include <glm/common.hpp>

namespace fluocast::segment {

namespace {

core::Status check_dims(glm::ivec3 dims) {
  GLint max_side = 0;
  glGetIntegerv(GL_MAX_3D_TEXTURE_SIZE, &max_side);
  if (dims.x < 1 || dims.y < 1 || dims.z < 1 || dims.x > max_side || dims.y > max_side || dims.z > max_side) {
    return core::make_error(core::ErrorCode::kUnsupported,
                            "volume dimensions must be 1.." + std::to_string(max_side) + " per axis for the GPU");
  }
  return {};
}

}  // namespace

core::Result<ChannelTexture> ChannelTexture::upload(const core::Volume& volume) {
  return upload(volume, VolumeFrame{volume.dims(), volume.spacing_um()}, volume.intensity_scale());
}

core::Result<ChannelTexture> ChannelTexture::upload(const core::Volume& volume, const VolumeFrame& frame,
                                                    double intensity_scale) {
  const glm::ivec3 dims = volume.dims();
  if (frame.dims != dims) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "channel box and frame dimensions differ");
  }
  if (auto s = check_dims(dims); !s) return s.error();
  GLenum internal = GL_R8;
  GLenum type = GL_UNSIGNED_BYTE;
  switch (volume.type()) {
    case core::DataType::kU8: internal = GL_R8; type = GL_UNSIGNED_BYTE; break;
    case core::DataType::kU16: internal = GL_R16; type = GL_UNSIGNED_SHORT; break;
    case core::DataType::kF32: internal = GL_R32F; type = GL_FLOAT; break;
  }
  ChannelTexture out;
  out.owned_ = gpu::Texture::create(GL_TEXTURE_3D);
  glTextureStorage3D(out.owned_.id(), 1, internal, dims.x, dims.y, dims.z);
  glTextureParameteri(out.owned_.id(), GL_TEXTURE_MIN_FILTER, GL_NEAREST);
  glTextureParameteri(out.owned_.id(), GL_TEXTURE_MAG_FILTER, GL_NEAREST);
  glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
  glTextureSubImage3D(out.owned_.id(), 0, 0, 0, 0, dims.x, dims.y, dims.z, GL_RED, type, volume.bytes().data());
  if (GLenum e = gpu::take_gl_error(); e != GL_NO_ERROR) {
    return core::make_error(core::ErrorCode::kGpu, "channel upload failed (GL error " + std::to_string(e) + ")");
  }
  out.frame_ = frame;
  out.intensity_scale_ = intensity_scale;
  return out;
}

ChannelTexture ChannelTexture::borrow(GLuint texture, const VolumeFrame& frame, double intensity_scale) {
  ChannelTexture out;
  out.borrowed_ = texture;
  out.frame_ = frame;
  out.intensity_scale_ = intensity_scale;
  return out;
}

core::Result<MaskVolume> MaskVolume::create(const VolumeFrame& frame) {
  if (auto s = check_dims(frame.dims); !s) return s.error();
  MaskVolume out;
  out.frame_ = frame;
  out.texture_ = gpu::Texture::create(GL_TEXTURE_3D);
  glTextureStorage3D(out.texture_.id(), 1, GL_R8, frame.dims.x, frame.dims.y, frame.dims.z);
  out.host_ = core::Volume(frame.dims, core::DataType::kU8, frame.spacing_um);
  if (auto s = out.clear(); !s) return s.error();
  return out;
}

core::Status MaskVolume::upload(const core::Volume& mask) {
  if (mask.type() != core::DataType::kU8 || mask.dims() != frame_.dims) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "mask must be u8 with the channel's dimensions");
  }
  glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
  glTextureSubImage3D(texture_.id(), 0, 0, 0, 0, frame_.dims.x, frame_.dims.y, frame_.dims.z, GL_RED,
                      GL_UNSIGNED_BYTE, mask.bytes().data());
  host_ = mask;
  host_.set_spacing_um(frame_.spacing_um);
  sums_.reset();
  if (GLenum e = gpu::take_gl_error(); e != GL_NO_ERROR) {
    return core::make_error(core::ErrorCode::kGpu, "mask upload failed (GL error " + std::to_string(e) + ")");
  }
  return {};
}

core::Status MaskVolume::clear() {
  const std::uint8_t zero = 0;
  glClearTexImage(texture_.id(), 0, GL_RED, GL_UNSIGNED_BYTE, &zero);
  std::fill(host_.bytes().begin(), host_.bytes().end(), std::byte{0});
  sums_ = MaskSums{};
  sums_have_intensity_ = true;
  if (GLenum e = gpu::take_gl_error(); e != GL_NO_ERROR) {
    return core::make_error(core::ErrorCode::kGpu, "mask clear failed (GL error " + std::to_string(e) + ")");
  }
  return {};
}

void MaskVolume::read_back() {
  sums_.reset();
  glMemoryBarrier(GL_TEXTURE_UPDATE_BARRIER_BIT);
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glGetTextureImage(texture_.id(), 0, GL_RED, GL_UNSIGNED_BYTE, static_cast<GLsizei>(host_.byte_size()),
                    host_.bytes().data());
}

}  // namespace fluocast::segment

namespace fluocast::segment {

void MaskVolume::read_back_region(glm::ivec3 lo, glm::ivec3 size, bool zero_outside) {
  sums_.reset();
  const glm::ivec3 d = frame_.dims;
  lo = glm::clamp(lo, glm::ivec3(0), d);
  size = glm::clamp(size, glm::ivec3(0), d - lo);
  if (zero_outside) std::fill(host_.bytes().begin(), host_.bytes().end(), std::byte{0});
  if (size.x == 0 || size.y == 0 || size.z == 0) return;
  if (size == d) {
    read_back();
    return;
  }
  staging_.resize(static_cast<std::size_t>(size.x) * size.y * size.z);
  glMemoryBarrier(GL_TEXTURE_UPDATE_BARRIER_BIT);
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glGetTextureSubImage(texture_.id(), 0, lo.x, lo.y, lo.z, size.x, size.y, size.z, GL_RED, GL_UNSIGNED_BYTE,
                       static_cast<GLsizei>(staging_.size()), staging_.data());
  auto out = host_.as<std::uint8_t>();
  std::size_t src = 0;
  for (int z = 0; z < size.z; ++z) {
    for (int y = 0; y < size.y; ++y, src += static_cast<std::size_t>(size.x)) {
      std::copy_n(staging_.begin() + static_cast<std::ptrdiff_t>(src), size.x,
                  out.begin() + static_cast<std::ptrdiff_t>(host_.index(lo.x, lo.y + y, lo.z + z)));
    }
  }
}

}  // namespace fluocast::segment
