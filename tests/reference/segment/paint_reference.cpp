#include "reference/segment/paint_reference.hpp"

#include <algorithm>
#include <cmath>
#include <thread>

#include <glm/common.hpp>
#include <glm/vector_relational.hpp>

#include "segment/stroke_raster.hpp"
#include "segment/view_projection.hpp"

namespace fluocast::reference {

namespace {

double pow_safe(double b, double e) { return b > 0.0 ? std::exp2(e * std::log2(b)) : 0.0; }

std::uint8_t quantize_u8(double u) { return static_cast<std::uint8_t>(std::floor(std::clamp(u, 0.0, 1.0) * 255.0 + 0.5)); }
std::uint16_t quantize_u16(double u) {
  return static_cast<std::uint16_t>(std::floor(std::clamp(u, 0.0, 1.0) * 65535.0 + 0.5));
}

constexpr double kThreeSigma = 2.1213203435596424;  // 3/√2

double falloff(const segment::BrushSettings& b, double d, double k2) {
  if (b.three_sigma_cutoff && d > kThreeSigma * std::sqrt(k2)) return 0.0;
  return std::exp(-d * d / k2);
}

bool boundary_on(const core::ChannelParams& tf) {
  return !(tf.boundary_low == 0.0f && tf.boundary_high == tf.boundary_max);
}

// Everything the seed pass needs per voxel except the region test.
struct FieldInputs {
  const core::Volume& channel;
  const core::ChannelParams& tf;
  const segment::BrushSettings& brush;
  double scale;
  bool need_gradient;
};

double scaled_at(const FieldInputs& in, glm::ivec3 v) {
  const glm::ivec3 d = in.channel.dims();
  v = glm::clamp(v, glm::ivec3(0), d - 1);
  return tf_scaled(in.tf, in.scale, in.channel.normalized(v.x, v.y, v.z));
}

// (value V before weighting, gradients) → g; also whether V·w exceeds τ.
void evaluate_voxel(const FieldInputs& in, glm::ivec3 v, double weight, double& g, bool& above_threshold) {
  const double x = scaled_at(in, v);
  double grad_voxel = 0.0;
  double grad_um = 0.0;
  if (in.need_gradient) {
    const glm::dvec3 diff{scaled_at(in, v + glm::ivec3(1, 0, 0)) - scaled_at(in, v - glm::ivec3(1, 0, 0)),
                          scaled_at(in, v + glm::ivec3(0, 1, 0)) - scaled_at(in, v - glm::ivec3(0, 1, 0)),
                          scaled_at(in, v + glm::ivec3(0, 0, 1)) - scaled_at(in, v - glm::ivec3(0, 0, 1))};
    const glm::dvec3 s = in.channel.spacing_um();
    grad_voxel = 0.5 * std::sqrt(diff.x * diff.x + diff.y * diff.y + diff.z * diff.z);
    const glm::dvec3 du = diff / s;
    grad_um = 0.5 * std::sqrt(du.x * du.x + du.y * du.y + du.z * du.z);
  }
  const double value = tf_value(in.tf, x, grad_um) * weight;
  g = stopping(in.brush, value, grad_voxel);
  above_threshold = value > in.brush.seed_threshold;
}

bool inside_clip(const std::vector<segment::ClipPlane>& planes, glm::dvec3 p) {
  for (const auto& c : planes) {
    if (c.normal.x * p.x + c.normal.y * p.y + c.normal.z * p.z + c.offset < 0.0) return false;
  }
  return true;
}

glm::dvec3 voxel_world(const core::Volume& v, glm::ivec3 i) {
  const glm::dvec3 s = v.spacing_um();
  return (glm::dvec3(i) + 0.5) * s - 0.5 * glm::dvec3(v.dims()) * s;
}

}  // namespace

double tf_scaled(const core::ChannelParams& /*tf*/, double intensity_scale, double stored) {
  double x = intensity_scale * stored;
  if (std::isnan(x)) x = 0.0;
  return std::clamp(x, 0.0, 1.0);
}

double tf_value(const core::ChannelParams& tf, double x, double g) {
  if (tf.invert) x = 1.0 - x;
  const double lo = tf.low_threshold;
  const double hi = tf.high_threshold;
  const double w = tf.soft_threshold;
  if (x < lo - w || x > hi + w) return 0.0;
  if (x < lo) x *= (x - (lo - w)) / w;
  if (x > hi) x *= ((hi + w) - x) / w;
  if (boundary_on(tf)) {
    const double b_low = tf.boundary_low;
    const double b_high = tf.boundary_high;
    const double b_max = tf.boundary_max;
    double f = 0.0;
    if (g < b_low) {
      f = g / b_low;
    } else {
      const double q = std::min(5.0 * (g - b_low) * (b_max - b_high) / std::max(b_max * (b_high - b_low), 1e-6), 1e6);
      f = 1.0 + q * q;
    }
    x *= f;
  }
  const double u = std::clamp((x - tf.offset_low) / std::max(static_cast<double>(tf.offset_high) - tf.offset_low, 1e-6),
                              0.0, 1.0);
  return pow_safe(u, 1.0 / tf.gamma);
}

double stopping(const segment::BrushSettings& b, double value, double grad_voxel) {
  if (!(value > 0.0)) return 0.0;
  double g2 = 1.0;
  if (value < b.seed_threshold) g2 = b.value_falloff > 0.0 ? falloff(b, b.seed_threshold - value, b.value_falloff) : 0.0;
  double g1 = 1.0;
  if (b.edge_falloff > 0.0 && grad_voxel >= b.edge_threshold) {
    g1 = falloff(b, grad_voxel - b.edge_threshold, b.edge_falloff);
  }
  return g1 * g2;
}

DiffusionField stroke_field(const core::Volume& channel, const core::ChannelParams& tf,
                            const segment::StrokeRequest& request) {
  DiffusionField field;
  field.dims = channel.dims();
  field.stop.assign(channel.voxel_count(), 0);
  field.seed.assign(channel.voxel_count(), 0);
  auto raster = segment::rasterize_stroke(request);
  if (!raster) return field;
  const FieldInputs in{channel, tf, request.brush, channel.intensity_scale(),
                       boundary_on(tf) || request.brush.edge_falloff > 0.0};
  // Independent double-precision projection (the engine's is float, in the shader).
  const core::Camera& cam = request.camera;
  const glm::dvec3 eye = cam.eye();
  const glm::dvec3 right = cam.right();
  const glm::dvec3 up = cam.up();
  const glm::dvec3 fwd = cam.forward();
  const double w = request.viewport.width;
  const double h = request.viewport.height;
  const double aspect = w / h;
  const bool persp = cam.projection == core::Projection::kPerspective;
  const double tan_half = std::tan(cam.fov_y_deg * 3.14159265358979323846 / 360.0);
  const glm::dvec2 half = persp ? glm::dvec2(tan_half * aspect, tan_half)
                                : glm::dvec2(cam.ortho_height_um * 0.5 * aspect, cam.ortho_height_um * 0.5);
  const bool make_seeds = request.type != segment::BrushType::kDiffuse;
  const glm::ivec3 d = channel.dims();
  std::size_t i = 0;
  for (int z = 0; z < d.z; ++z) {
    for (int y = 0; y < d.y; ++y) {
      for (int x = 0; x < d.x; ++x, ++i) {
        const glm::dvec3 p = voxel_world(channel, {x, y, z});
        if (!inside_clip(request.clip_planes, p)) continue;
        const glm::dvec3 e = p - eye;
        glm::dvec2 ndc{e.x * right.x + e.y * right.y + e.z * right.z, e.x * up.x + e.y * up.y + e.z * up.z};
        if (persp) {
          const double depth = e.x * fwd.x + e.y * fwd.y + e.z * fwd.z;
          if (!(depth > 1e-6)) continue;
          ndc /= depth * half;
        } else {
          ndc /= half;
        }
        const double px = std::floor((ndc.x + 1.0) * 0.5 * w);
        const double py = std::floor((1.0 - ndc.y) * 0.5 * h);
        if (!(px >= 0.0 && py >= 0.0 && px < w && py < h)) continue;
        const int ix = static_cast<int>(px);
        const int iy = static_cast<int>(py);
        const auto coverage = raster->at(ix, iy);
        if (coverage == segment::Coverage::kNone) continue;
        const double weight =
            request.weight_map ? request.weight_map->weights[static_cast<std::size_t>(iy) * request.viewport.width + ix]
                               : 1.0;
        double g = 0.0;
        bool above = false;
        evaluate_voxel(in, {x, y, z}, weight, g, above);
        field.stop[i] = quantize_u16(g);
        if (make_seeds && coverage == segment::Coverage::kInner && above) field.seed[i] = 1;
      }
    }
  }
  return field;
}

DiffusionField growth_field(const core::Volume& channel, const core::ChannelParams& tf,
                            const segment::SeedGrowthRequest& request) {
  DiffusionField field;
  field.dims = channel.dims();
  field.stop.assign(channel.voxel_count(), 0);
  field.seed.assign(channel.voxel_count(), 0);
  const FieldInputs in{channel, tf, request.brush, channel.intensity_scale(),
                       boundary_on(tf) || request.brush.edge_falloff > 0.0};
  const glm::ivec3 d = channel.dims();
  std::size_t i = 0;
  for (int z = 0; z < d.z; ++z) {
    for (int y = 0; y < d.y; ++y) {
      for (int x = 0; x < d.x; ++x, ++i) {
        if (!inside_clip(request.clip_planes, voxel_world(channel, {x, y, z}))) continue;
        double g = 0.0;
        bool above = false;
        evaluate_voxel(in, {x, y, z}, 1.0, g, above);
        field.stop[i] = quantize_u16(g);
      }
    }
  }
  for (const auto& s : request.seeds) field.seed[channel.index(s.x, s.y, s.z)] = 1;
  return field;
}

DiffusionRun diffuse(core::Volume& mask, const DiffusionField& field, int iterations, int threads,
                     const std::function<void(const core::Volume&)>& observer) {
  DiffusionRun run;
  const glm::ivec3 d = field.dims;
  core::Volume next = mask;
  threads = std::clamp(threads, 1, std::max(d.z, 1));
  for (int it = 0; it < iterations; ++it) {
    const auto src = mask.as<const std::uint8_t>();
    auto dst = next.as<std::uint8_t>();
    std::vector<std::size_t> changed(static_cast<std::size_t>(threads), 0);
    auto slab = [&](int t) {
      const int z0 = d.z * t / threads;
      const int z1 = d.z * (t + 1) / threads;
      for (int z = z0; z < z1; ++z) {
        for (int y = 0; y < d.y; ++y) {
          for (int x = 0; x < d.x; ++x) {
            const std::size_t i = (static_cast<std::size_t>(z) * d.y + y) * d.x + x;
            const std::uint8_t u8 = src[i];
            const double g = field.stop[i] / 65535.0;
            if (!(g > 0.0) || u8 == 255) { dst[i] = u8; continue; }
            std::uint8_t m = u8;
            for (int zz = std::max(z - 1, 0); zz <= std::min(z + 1, d.z - 1); ++zz)
              for (int yy = std::max(y - 1, 0); yy <= std::min(y + 1, d.y - 1); ++yy)
                for (int xx = std::max(x - 1, 0); xx <= std::min(x + 1, d.x - 1); ++xx)
                  m = std::max(m, src[(static_cast<std::size_t>(zz) * d.y + yy) * d.x + xx]);
            const double u = u8 / 255.0;
            const double delta = m / 255.0;
            const std::uint8_t out = std::max(quantize_u8(std::min(u + g * (delta - u), delta)), u8);
            if (out != u8) ++changed[static_cast<std::size_t>(t)];
            dst[i] = out;
          }
        }
      }
    };
    if (threads == 1) {
      slab(0);
    } else {
      std::vector<std::thread> pool;
      for (int t = 0; t < threads; ++t) pool.emplace_back(slab, t);
      for (auto& th : pool) th.join();
    }
    std::swap(mask, next);
    std::size_t total = 0;
    for (auto c : changed) total += c;
    run.changed_per_iteration.push_back(total);
    ++run.iterations;
    if (observer) observer(mask);
    if (total == 0) { run.converged = true; break; }
  }
  return run;
}

core::Result<TwinOutcome> paint_stroke(const core::Volume& channel, const core::ChannelParams& tf,
                                       const segment::StrokeRequest& request, const core::Volume& mask_before,
                                       int threads, const std::function<void(const core::Volume&)>& observer) {
  if (auto s = core::validate(tf); !s) return s.error();
  auto raster = segment::rasterize_stroke(request);
  if (!raster) return raster.error();
  if (mask_before.dims() != channel.dims() || mask_before.type() != core::DataType::kU8) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "mask and channel dimensions differ");
  }
  const DiffusionField field = stroke_field(channel, tf, request);
  const bool from_mask = request.type == segment::BrushType::kAppend || request.type == segment::BrushType::kDiffuse;
  core::Volume work = from_mask ? mask_before : core::Volume(channel.dims(), core::DataType::kU8, channel.spacing_um());
  auto wv = work.as<std::uint8_t>();
  for (std::size_t i = 0; i < wv.size(); ++i) {
    if (field.seed[i]) wv[i] = 255;
  }
  const segment::VolumeFrame frame{channel.dims(), channel.spacing_um()};
  const segment::ViewProjection view(request.camera, request.viewport);
  const bool any_region = std::any_of(field.stop.begin(), field.stop.end(), [](auto g) { return g > 0; }) ||
                          std::any_of(field.seed.begin(), field.seed.end(), [](auto s) { return s != 0; });
  const int iterations = segment::effective_iterations(request.brush, raster->max_outer_radius_px(), view, frame);
  TwinOutcome out;
  out.run = any_region ? diffuse(work, field, iterations, threads, observer) : DiffusionRun{};
  if (request.type == segment::BrushType::kErase) {
    out.mask = mask_before;
    auto m = out.mask.as<std::uint8_t>();
    const auto e = work.as<const std::uint8_t>();
    for (std::size_t i = 0; i < m.size(); ++i) m[i] = static_cast<std::uint8_t>(std::max(int{m[i]} - int{e[i]}, 0));
  } else {
    out.mask = std::move(work);
  }
  return out;
}

core::Result<TwinOutcome> grow_from_seeds(const core::Volume& channel, const core::ChannelParams& tf,
                                          const segment::SeedGrowthRequest& request, int threads) {
  if (auto s = core::validate(tf); !s) return s.error();
  if (auto s = segment::validate(request.brush); !s) return s.error();
  if (request.seeds.empty()) return core::make_error(core::ErrorCode::kInvalidArgument, "no seed points");
  for (const auto& s : request.seeds) {
    if (glm::any(glm::lessThan(s, glm::ivec3(0))) || glm::any(glm::greaterThanEqual(s, channel.dims()))) {
      return core::make_error(core::ErrorCode::kInvalidArgument, "seed lies outside the volume");
    }
  }
  const DiffusionField field = growth_field(channel, tf, request);
  TwinOutcome out;
  out.mask = core::Volume(channel.dims(), core::DataType::kU8, channel.spacing_um());
  auto m = out.mask.as<std::uint8_t>();
  for (std::size_t i = 0; i < m.size(); ++i) {
    if (field.seed[i]) m[i] = 255;
  }
  out.run = diffuse(out.mask, field, request.brush.iterations, threads);
  return out;
}

}  // namespace fluocast::reference
