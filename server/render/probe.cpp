#include "render/probe.hpp"

#include "render/volume_renderer.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <optional>

#include <glm/geometric.hpp>

namespace fluocast::render {

namespace {

constexpr int kMipRefineLevels = 2;  // MIP_REFINE_LEVELS of shaders/raycast.frag.glsl

float pow_safe(float b, float e) { return b > 0.0f ? std::exp2(e * std::log2(b)) : 0.0f; }

// A voxel as the GPU texture holds it: normalized; float NaN/-Inf -> 0, +Inf -> largest finite.
float stored_voxel(const core::Volume& v, int x, int y, int z) {
  const std::size_t i = v.index(x, y, z);
  switch (v.type()) {
    case core::DataType::kU8: return static_cast<float>(v.as<std::uint8_t>()[i]) / 255.0f;
    case core::DataType::kU16: return static_cast<float>(v.as<std::uint16_t>()[i]) / 65535.0f;
    case core::DataType::kF32: {
      const float r = v.as<float>()[i];
      if (std::isfinite(r)) return r;
      if (std::isnan(r) || r < 0.0f) return 0.0f;
      return static_cast<float>(std::max(v.max_value(), 0.0));
    }
  }
  return 0.0f;
}

// Stored voxels of one channel as the GPU texture holds them. In memory: read in place. Streamed
// (issue #9, a channel larger than the host budget): the ray's voxels are read through the source
// in tiles of kTile³ on first use and kept for this probe only (at most kMaxTiles: bounded memory,
// and a ray walks forward so the oldest tile is the one to drop). A failed read is remembered and
// turns the probe into that error.
class VoxelReader {
 public:
  explicit VoxelReader(const core::Volume& v) : v_(v) {}
  const core::Volume& volume() const { return v_; }
  const std::optional<core::Error>& error() const { return error_; }

  float at(int x, int y, int z) {
    if (!v_.is_streamed()) return stored_voxel(v_, x, y, z);
    const glm::ivec3 index(x / kTile, y / kTile, z / kTile);
    const Tile* tile = find(index);
    if (tile == nullptr) return 0.0f;
    const glm::ivec3 local = glm::ivec3(x, y, z) - tile->lo;
    return tile->values[(static_cast<std::size_t>(local.z) * tile->size.y + static_cast<std::size_t>(local.y)) *
                            tile->size.x +
                        static_cast<std::size_t>(local.x)];
  }

 private:
  static constexpr int kTile = 32;
  static constexpr std::size_t kMaxTiles = 32;  // 4 MiB of floats at most
  struct Tile {
    glm::ivec3 index{0};
    glm::ivec3 lo{0};
    glm::ivec3 size{0};
    std::vector<float> values;
    std::uint64_t last_use = 0;
  };

  const Tile* find(glm::ivec3 index) {
    if (last_ != nullptr && last_->index == index) return last_;
    for (Tile& t : tiles_) {
      if (t.index == index) {
        t.last_use = ++clock_;
        return last_ = &t;
      }
    }
    if (error_) return nullptr;
    Tile tile;
    tile.index = index;
    tile.lo = index * kTile;
    tile.size = glm::min(tile.lo + kTile, v_.dims()) - tile.lo;
    const std::size_t voxels =
        static_cast<std::size_t>(tile.size.x) * static_cast<std::size_t>(tile.size.y) * static_cast<std::size_t>(tile.size.z);
    std::vector<std::byte> bytes(voxels * core::bytes_per_voxel(v_.type()));
    if (auto s = v_.read_box(tile.lo, tile.size, bytes); !s) {
      error_ = s.error();
      return nullptr;
    }
    tile.values.resize(voxels);
    for (std::size_t i = 0; i < voxels; ++i) tile.values[i] = stored_value(bytes.data(), i);
    tile.last_use = ++clock_;
    if (tiles_.size() >= kMaxTiles) {
      auto oldest = std::min_element(tiles_.begin(), tiles_.end(),
                                     [](const Tile& a, const Tile& b) { return a.last_use < b.last_use; });
      *oldest = std::move(tile);
      return last_ = &*oldest;
    }
    tiles_.push_back(std::move(tile));
    return last_ = &tiles_.back();
  }

  // stored_voxel's conversion for voxel i of a box of bytes.
  float stored_value(const std::byte* bytes, std::size_t i) const {
    switch (v_.type()) {
      case core::DataType::kU8: return static_cast<float>(reinterpret_cast<const std::uint8_t*>(bytes)[i]) / 255.0f;
      case core::DataType::kU16: {
        std::uint16_t value;
        std::memcpy(&value, bytes + i * 2, 2);
        return static_cast<float>(value) / 65535.0f;
      }
      case core::DataType::kF32: {
        float r;
        std::memcpy(&r, bytes + i * 4, 4);
        if (std::isfinite(r)) return r;
        if (std::isnan(r) || r < 0.0f) return 0.0f;
        return static_cast<float>(std::max(v_.max_value(), 0.0));
      }
    }
    return 0.0f;
  }

  const core::Volume& v_;
  std::vector<Tile> tiles_;
  Tile* last_ = nullptr;
  std::uint64_t clock_ = 0;
  std::optional<core::Error> error_;
};

// Trilinear sample (GL texture conventions, clamp to edge) of the normalized stored value.
float sample_reader(VoxelReader& reader, glm::vec3 tc) {
  const glm::ivec3 n = reader.volume().dims();
  int i0[3];
  int i1[3];
  float w[3];
  for (int a = 0; a < 3; ++a) {
    const float u = tc[a] * static_cast<float>(n[a]) - 0.5f;
    const float fl = std::floor(u);
    w[a] = u - fl;
    const int base = static_cast<int>(std::clamp(fl, -1.0f, static_cast<float>(n[a])));
    i0[a] = std::clamp(base, 0, n[a] - 1);
    i1[a] = std::clamp(base + 1, 0, n[a] - 1);
  }
  float value = 0.0f;
  for (int corner = 0; corner < 8; ++corner) {
    const int x = (corner & 1) ? i1[0] : i0[0];
    const int y = (corner & 2) ? i1[1] : i0[1];
    const int z = (corner & 4) ? i1[2] : i0[2];
    const float k = ((corner & 1) ? w[0] : 1.0f - w[0]) * ((corner & 2) ? w[1] : 1.0f - w[1]) *
                    ((corner & 4) ? w[2] : 1.0f - w[2]);
    if (k != 0.0f) value += k * reader.at(x, y, z);
  }
  return value;
}

double storage_units(const core::Volume& v) {
  switch (v.type()) {
    case core::DataType::kU8: return 255.0;
    case core::DataType::kU16: return 65535.0;
    case core::DataType::kF32: return 1.0;
  }
  return 1.0;
}

float scaled(const GpuChannelTf& tf, float stored) {
  float x = tf.color_scale[3] * stored;
  if (std::isnan(x)) x = 0.0f;
  return std::clamp(x, 0.0f, 1.0f);
}

void slab(glm::vec3 origin, glm::vec3 dir, glm::vec3 lo, glm::vec3 hi, float& t_near, float& t_far) {
  for (int a = 0; a < 3; ++a) {
    const float inv = 1.0f / dir[a];  // ±Inf for axis-parallel rays, as in the shader
    const float t0 = (lo[a] - origin[a]) * inv;
    const float t1 = (hi[a] - origin[a]) * inv;
    t_near = std::max(t_near, std::min(t0, t1));
    t_far = std::min(t_far, std::max(t0, t1));
  }
}

struct Ray {
  glm::vec3 origin;
  glm::vec3 dir;
  float t_near = 0.0f;
  float t_far = 0.0f;
};

// shaders/ray_setup.glsl: make_ray + intersect_box.
bool make_ray(const FrameSetup& f, glm::vec2 pixel, Ray& ray) {
  const glm::vec2 ndc = pixel / glm::vec2(f.width, f.height) * 2.0f - 1.0f;
  if (f.perspective) {
    ray.origin = f.eye;
    ray.dir = glm::normalize(f.forward + f.right * (ndc.x * f.half_view.x) + f.up * (ndc.y * f.half_view.y));
  } else {
    ray.origin = f.eye + f.right * (ndc.x * f.half_view.x) + f.up * (ndc.y * f.half_view.y);
    ray.dir = f.forward;
  }
  ray.t_near = -3.0e38f;
  ray.t_far = 3.0e38f;
  slab(ray.origin, ray.dir, f.box_lo, f.box_hi, ray.t_near, ray.t_far);
  slab(f.clip_from_world * ray.origin, f.clip_from_world * ray.dir, f.clip_lo, f.clip_hi, ray.t_near, ray.t_far);
  if (f.perspective) ray.t_near = std::max(ray.t_near, 0.0f);
  return ray.t_far > ray.t_near;
}

glm::vec3 to_texture(const FrameSetup& f, glm::vec3 p) { return p / f.extent + 0.5f; }

bool needs_gradient(const GpuChannelTf& tf, bool mip) {
  return tf.boundary[3] > 0.5f || (!mip && tf.emission[2] > 0.0f);
}

float gradient_magnitude(VoxelReader& v, const GpuChannelTf& tf, const FrameSetup& f, glm::vec3 tc) {
  const glm::vec3 texel = 1.0f / glm::vec3(f.dims);
  glm::vec3 diff;
  for (int a = 0; a < 3; ++a) {
    glm::vec3 d(0.0f);
    d[a] = texel[a];
    diff[a] = scaled(tf, sample_reader(v, tc + d)) - scaled(tf, sample_reader(v, tc - d));
  }
  return glm::length(diff / (2.0f * f.spacing));
}

// Channel c's x and t at texture coordinate tc.
void evaluate(VoxelReader& v, const GpuChannelTf& tf, const FrameSetup& f, glm::vec3 tc, ProbeChannel& out) {
  const float stored = sample_reader(v, tc);
  out.x = scaled(tf, stored);
  out.raw = static_cast<double>(stored) * storage_units(v.volume());
  const float g = needs_gradient(tf, f.mip) ? gradient_magnitude(v, tf, f, tc) : 0.0f;
  out.t = tf_value_cpu(tf, out.x, g);
}

void read_uncast(VoxelReader& v, const FrameSetup& f, glm::vec3 p, ProbeChannel& out) {
  const float stored = sample_reader(v, to_texture(f, p));
  out.raw = static_cast<double>(stored) * storage_units(v.volume());
  out.x = std::clamp(static_cast<float>(v.volume().intensity_scale()) * stored, 0.0f, 1.0f);
  out.position = p;
}

glm::ivec3 voxel_of(const FrameSetup& f, glm::vec3 p) {
  const glm::vec3 u = (p - f.box_lo) / f.spacing;
  return glm::clamp(glm::ivec3(glm::floor(u)), glm::ivec3(0), f.dims - 1);
}

}  // namespace

float sample_volume(const core::Volume& volume, glm::vec3 tc) {
  VoxelReader reader(volume);
  return sample_reader(reader, tc);
}

float tf_value_cpu(const GpuChannelTf& c, float x, float g) {
  if (c.window[3] > 0.5f) x = 1.0f - x;
  const float lo = c.window[0];
  const float hi = c.window[1];
  const float w = c.window[2];
  if (x < lo - w || x > hi + w) return 0.0f;
  if (x < lo) x *= (x - (lo - w)) / w;
  if (x > hi) x *= ((hi + w) - x) / w;
  if (c.boundary[3] > 0.5f) {
    const float b_low = c.boundary[0];
    const float b_high = c.boundary[1];
    const float b_max = c.boundary[2];
    float factor;
    if (g < b_low) {
      factor = g / b_low;
    } else {
      const float q = std::min(5.0f * (g - b_low) * (b_max - b_high) / std::max(b_max * (b_high - b_low), 1e-6f), 1e6f);
      factor = 1.0f + q * q;
    }
    x *= factor;
  }
  const float u = std::clamp((x - c.tone[0]) / std::max(c.tone[1] - c.tone[0], 1e-6f), 0.0f, 1.0f);
  return c.tone[2] == 1.0f ? u : pow_safe(u, 1.0f / c.tone[2]);
}

core::Result<ProbeOutcome> probe_pixel(const core::Timepoint& timepoint, const FrameSetup& f, glm::vec2 pixel) {
  if (!std::isfinite(pixel.x) || !std::isfinite(pixel.y)) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "probe position is not finite");
  }
  if (timepoint.channels.size() > static_cast<std::size_t>(std::numeric_limits<int>::max())) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "too many channels");
  }
  // One reader per channel for this call: a streamed channel reads only the ray's tiles.
  std::vector<VoxelReader> readers;
  readers.reserve(timepoint.channels.size());
  for (const auto& channel : timepoint.channels) readers.emplace_back(*channel);
  ProbeOutcome out;
  out.channels.resize(timepoint.channels.size());
  for (int c : f.cast_channels) out.channels[static_cast<std::size_t>(c)].cast = true;
  Ray ray;
  if (f.cast_channels.empty() || !make_ray(f, pixel, ray)) return out;
  const float span = ray.t_far - ray.t_near;
  const std::size_t cast = f.cast_channels.size();
  std::vector<ProbeChannel> best(cast);  // MIP: each cast channel's maximum so far
  std::vector<float> best_s(cast, 0.0f);  // ... and where along the ray it was sampled
  for (int i = 0; i < f.max_steps; ++i) {
    const float s = (static_cast<float>(i) + 0.5f) * f.step_um;
    if (s >= span) break;
    const glm::vec3 p = ray.origin + ray.dir * (ray.t_near + s);
    const glm::vec3 tc = to_texture(f, p);
    if (f.mip) {
      for (std::size_t k = 0; k < cast; ++k) {
        ProbeChannel sample;
        evaluate(readers[static_cast<std::size_t>(f.cast_channels[k])], f.channel_block[k], f, tc, sample);
        if (sample.t > best[k].t) {
          sample.position = p;
          sample.hit = true;
          best[k] = sample;
          best_s[k] = s;
        }
      }
      continue;
    }
    bool visible = false;
    for (std::size_t k = 0; k < cast && !visible; ++k) {
      ProbeChannel sample;
      evaluate(readers[static_cast<std::size_t>(f.cast_channels[k])], f.channel_block[k], f, tc, sample);
      // The shader skips t <= 0 and scales the opacity by the alpha slider (> 0 for cast channels).
      visible = sample.t > 0.0f;
    }
    if (!visible) continue;
    out.hit = true;
    out.position = p;
    for (std::size_t c = 0; c < timepoint.channels.size(); ++c) {
      ProbeChannel& ch = out.channels[c];
      read_uncast(readers[c], f, p, ch);
    }
    for (std::size_t k = 0; k < cast; ++k) {
      ProbeChannel& ch = out.channels[static_cast<std::size_t>(f.cast_channels[k])];
      evaluate(readers[static_cast<std::size_t>(f.cast_channels[k])], f.channel_block[k], f, tc, ch);
      ch.cast = true;
      ch.hit = ch.t > 0.0f;
      ch.position = p;
    }
    break;
  }
  if (f.mip) {
    // The image's MIP refines the maximum around its best sample where the pass takes the
    // maximum of x (raycast.frag.glsl MIP_OF_VALUE): the same looks here, so the probe reads the
    // value shown.
    for (std::size_t k = 0; k < cast; ++k) {
      if (!best[k].hit) continue;
      bool refined = false;
      for (const LayerSetup& layer : f.layers) {
        const int block = static_cast<int>(k);
        if (block >= layer.first && block < layer.first + layer.count) {
          refined = VolumeRenderer::mip_of_value_exact(f, layer.first, layer.count);
        }
      }
      if (!refined) continue;
      VoxelReader& v = readers[static_cast<std::size_t>(f.cast_channels[k])];
      float centre = best_s[k];
      float h = 0.5f * f.step_um;
      for (int level = 0; level < kMipRefineLevels; ++level) {
        float next = centre;
        for (const float s : {std::max(centre - h, 0.0f), std::min(centre + h, span)}) {
          const glm::vec3 p = ray.origin + ray.dir * (ray.t_near + s);
          ProbeChannel sample;
          evaluate(v, f.channel_block[k], f, to_texture(f, p), sample);
          if (sample.x > best[k].x) {
            sample.position = p;
            sample.hit = true;
            best[k] = sample;
            next = s;
          }
        }
        centre = next;
        h *= 0.5f;
      }
    }
    for (std::size_t k = 0; k < cast; ++k) {
      if (!best[k].hit) continue;
      if (!out.hit) out.position = best[k].position;  // the first cast channel with a maximum
      out.hit = true;
    }
    if (out.hit) {
      for (std::size_t c = 0; c < timepoint.channels.size(); ++c) read_uncast(readers[c], f, out.position, out.channels[c]);
      for (std::size_t k = 0; k < cast; ++k) {
        ProbeChannel& ch = out.channels[static_cast<std::size_t>(f.cast_channels[k])];
        if (best[k].hit) ch = best[k];
        ch.cast = true;
      }
    }
  }
  for (const VoxelReader& reader : readers) {
    if (reader.error()) return *reader.error();
  }
  if (out.hit) out.voxel = voxel_of(f, out.position);
  return out;
}

core::Result<ProbeOutcome> probe_view(const core::Timepoint& timepoint, const core::Scene& scene, int width, int height,
                                      double x, double y) {
  if (!(x >= 0.0 && x <= 1.0 && y >= 0.0 && y <= 1.0)) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "probe position must lie in [0, 1]");
  }
  auto frame = make_frame_setup(&timepoint, scene, width, height);
  if (!frame) return frame.error();
  // Top-left, y down -> GL's bottom-left pixel coordinates.
  const glm::vec2 pixel(static_cast<float>(x * width), static_cast<float>((1.0 - y) * height));
  return probe_pixel(timepoint, *frame, pixel);
}

}  // namespace fluocast::render
