#include "reference/render/reference_raycaster.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <glm/geometric.hpp>
#include <glm/gtc/quaternion.hpp>
#include <glm/trigonometric.hpp>

namespace fluocast::reference {

namespace {

double pow_safe(double b, double e) { return b > 0.0 ? std::exp2(e * std::log2(b)) : 0.0; }

// Float voxels as the renderer uploads them: NaN and -Inf -> 0, +Inf -> the largest finite value.
double stored_value(const core::Volume& v, int x, int y, int z) {
  const double r = v.normalized(x, y, z);
  if (v.type() != core::DataType::kF32 || std::isfinite(r)) return r;
  if (std::isnan(r) || r < 0.0) return 0.0;
  return std::max(v.max_value(), 0.0);
}

}  // namespace

double sample_trilinear(const core::Volume& volume, glm::dvec3 tc) {
  const glm::ivec3 n = volume.dims();
  double value = 0.0;
  int i0[3];
  int i1[3];
  double f[3];
  for (int a = 0; a < 3; ++a) {
    const double u = tc[a] * n[a] - 0.5;
    const double fl = std::floor(u);
    f[a] = u - fl;
    const int base = static_cast<int>(std::clamp(fl, -1.0, static_cast<double>(n[a])));
    i0[a] = std::clamp(base, 0, n[a] - 1);
    i1[a] = std::clamp(base + 1, 0, n[a] - 1);
  }
  for (int corner = 0; corner < 8; ++corner) {
    const int x = (corner & 1) ? i1[0] : i0[0];
    const int y = (corner & 2) ? i1[1] : i0[1];
    const int z = (corner & 4) ? i1[2] : i0[2];
    const double w = ((corner & 1) ? f[0] : 1.0 - f[0]) * ((corner & 2) ? f[1] : 1.0 - f[1]) *
                     ((corner & 4) ? f[2] : 1.0 - f[2]);
    value += w * stored_value(volume, x, y, z);
  }
  return value;
}

double tf_scaled(const TfChannel& c, double stored) {
  double x = c.scale * stored;
  if (std::isnan(x)) x = 0.0;
  return std::clamp(x, 0.0, 1.0);
}

double tf_value(const TfChannel& c, double x, double g) {
  const core::ChannelParams& p = c.params;
  if (p.invert) x = 1.0 - x;
  const double lo = p.low_threshold;
  const double hi = p.high_threshold;
  const double w = p.soft_threshold;
  if (x < lo - w || x > hi + w) return 0.0;
  if (x < lo) x *= (x - (lo - w)) / w;
  if (x > hi) x *= ((hi + w) - x) / w;
  if (c.boundary) {
    const double b_low = p.boundary_low;
    const double b_high = p.boundary_high;
    const double b_max = p.boundary_max;
    double factor;
    if (g < b_low) {
      factor = g / b_low;
    } else {
      const double q = std::min(5.0 * (g - b_low) * (b_max - b_high) / std::max(b_max * (b_high - b_low), 1e-6), 1e6);
      factor = 1.0 + q * q;
    }
    x *= factor;
  }
  const double u = std::clamp((x - p.offset_low) / std::max<double>(p.offset_high - p.offset_low, 1e-6), 0.0, 1.0);
  return p.gamma == 1.0f ? u : pow_safe(u, 1.0 / p.gamma);
}

double tf_alpha(const TfChannel& c, double t, double step_ratio) {
  const double a = std::clamp(c.params.alpha_power == 1.0f ? t : pow_safe(t, c.params.alpha_power), 0.0, 1.0);
  return step_ratio == 1.0 ? a : 1.0 - pow_safe(1.0 - a, step_ratio);
}

double tf_shade(const TfChannel& c, glm::dvec3 grad, glm::dvec3 to_eye) {
  const double k = c.params.shading ? c.params.shading_strength : 0.0;
  const double len = glm::length(grad);
  if (k <= 0.0 || !(len > 1e-6)) return 1.0;
  const double d = std::abs(glm::dot(grad / len, to_eye));
  return (1.0 - k) + k * (d + 0.5 * pow_safe(d, c.params.shininess));
}

namespace {

// SPEC §4: c^(1/gamma) * f(L) on premultiplied colour, f(L) = L (L <= 1) or 1/(2 - L).
glm::dvec3 tone_map(glm::dvec3 c, const core::ToneParams& tone) {
  const double inv_gamma = 1.0 / static_cast<double>(tone.gamma);
  const double l = tone.luminance;
  const double factor = l <= 1.0 ? l : 1.0 / std::max(2.0 - l, 1e-3);
  return glm::dvec3(pow_safe(c.r, inv_gamma), pow_safe(c.g, inv_gamma), pow_safe(c.b, inv_gamma)) * factor;
}

}  // namespace

glm::dvec3 reference_colormap(core::Colormap map, double v) {
  v = std::clamp(v, 0.0, 1.0);
  auto clamp01 = [](glm::dvec3 c) { return glm::clamp(c, 0.0, 1.0); };
  switch (map) {
    case core::Colormap::kRainbow: {
      const double x = v * 4.0;
      return clamp01({x - 2.0, x < 2.0 ? x : 4.0 - x, 2.0 - x});
    }
    case core::Colormap::kHot: return clamp01({3.0 * v, 3.0 * v - 1.0, 3.0 * v - 2.0});
    case core::Colormap::kCool: return {v, 1.0 - v, 1.0};
    case core::Colormap::kDiverging: return v < 0.5 ? glm::dvec3(2.0 * v, 2.0 * v, 1.0) : glm::dvec3(1.0, 2.0 - 2.0 * v, 2.0 - 2.0 * v);
    case core::Colormap::kMonochrome:
    case core::Colormap::kNone: break;
  }
  return glm::dvec3(v);
}

namespace {

// The volume pass over the timepoint channels `cast` (depth mode: all of them at once).
// aux: the SPEC §4 overlay pass instead: (sum w shade, sum w, sum w depth01, 0) with w the
// front-to-back opacity weights and shade the full-strength headlight term.
std::vector<glm::dvec4> cast_channels(const core::Timepoint& timepoint, const core::Scene& scene, int width, int height,
                                      const std::vector<std::size_t>& cast, const ReferenceOverlays* overlays,
                                      bool aux = false) {
  std::vector<glm::dvec4> image(static_cast<std::size_t>(width) * height, glm::dvec4(0.0));

  const core::Volume& first = *timepoint.channels.front();
  const glm::dvec3 spacing = first.spacing_um();
  const glm::dvec3 dims(first.dims());
  const glm::dvec3 extent = dims * spacing;
  const glm::dvec3 lo = -extent * 0.5;
  const glm::dvec3 hi = extent * 0.5;
  const bool mip = scene.view.mode == core::RenderMode::kMip && !aux;
  const core::ClipParams& clip = scene.view.clip;
  const glm::dmat3 clip_from_world = glm::mat3_cast(glm::conjugate(glm::normalize(clip.rotation)));
  const glm::dvec3 clip_lo = lo + glm::dvec3(clip.low) * extent;
  const glm::dvec3 clip_hi = lo + glm::dvec3(clip.high) * extent;
  const core::Camera& cam = scene.view.camera;
  const bool perspective = cam.projection == core::Projection::kPerspective;
  const glm::dvec3 eye = cam.eye();
  const glm::dvec3 fwd = cam.forward();
  const glm::dvec3 right = cam.right();
  const glm::dvec3 up = cam.up();
  const double aspect = static_cast<double>(width) / height;
  glm::dvec2 half;
  if (perspective) {
    const double th = std::tan(glm::radians(cam.fov_y_deg) * 0.5);
    half = {th * aspect, th};
  } else {
    half = {cam.ortho_height_um * 0.5 * aspect, cam.ortho_height_um * 0.5};
  }
  const double finest = std::min({spacing.x, spacing.y, spacing.z});
  const double step = scene.view.sample_distance_voxels * finest;
  const double step_ratio = scene.view.sample_distance_voxels;
  const double diagonal = glm::length(extent);
  const int max_steps = static_cast<int>(std::min(16384.0, std::ceil(diagonal / step) + 1.0));
  const glm::dvec3 bg(scene.view.background);
  const double depth_cue = scene.view.depth_cue;
  const double centre_depth = glm::dot(-eye, fwd);
  const double depth_near = centre_depth - diagonal * 0.5;
  const double depth_far = centre_depth + diagonal * 0.5;

  std::vector<TfChannel> tfs;
  std::vector<const core::Volume*> volumes;
  std::vector<const core::Volume*> masks;
  std::vector<glm::dvec3> tints;
  for (std::size_t c : cast) {
    const core::Volume* mask = nullptr;
    if (overlays != nullptr && c < overlays->selection_masks.size()) mask = overlays->selection_masks[c];
    masks.push_back(mask);
    tints.push_back(reference_selection_tint(glm::dvec3(scene.channels[c].color)));
    const core::ChannelParams& p = scene.channels[c];
    TfChannel tf;
    tf.color = glm::dvec3(p.color);
    tf.scale = static_cast<float>(timepoint.channels[c]->intensity_scale());  // the GPU gets a float
    tf.params = p;
    tf.boundary = p.boundary_low > 0.0f || p.boundary_high != p.boundary_max;
    tfs.push_back(tf);
    volumes.push_back(timepoint.channels[c].get());
  }
  // MIP of a transfer function non-decreasing in x (not inverted, nothing cut above, no boundary
  // extraction) without selection masks: the maximum of x is refined around its best sample
  // (raycast.frag.glsl MIP_OF_VALUE): two halvings of the half step, two samples each, clamped to
  // the ray's piece in the box, only where t of the maximum is above 0.
  constexpr int kMipRefineLevels = 2;
  bool refine_mip = mip;
  for (std::size_t c = 0; c < tfs.size(); ++c) {
    const core::ChannelParams& p = tfs[c].params;
    if (p.invert || p.high_threshold < 1.0f || tfs[c].boundary) refine_mip = false;
  }
  if (overlays != nullptr) {
    for (const core::Volume* m : overlays->selection_masks) {
      if (m != nullptr) refine_mip = false;
    }
  }
  const glm::dvec3 texel = 1.0 / dims;
  auto channel_x = [&](std::size_t c, glm::dvec3 tc) { return tf_scaled(tfs[c], sample_trilinear(*volumes[c], tc)); };
  auto selection_u = [&](std::size_t c, glm::dvec3 tc) {
    return masks[c] == nullptr ? 0.0 : std::clamp(sample_trilinear(*masks[c], tc), 0.0, 1.0);
  };
  auto gradient = [&](std::size_t c, glm::dvec3 tc) {
    const glm::dvec3 dx(texel.x, 0, 0), dy(0, texel.y, 0), dz(0, 0, texel.z);
    const glm::dvec3 diff(channel_x(c, tc + dx) - channel_x(c, tc - dx), channel_x(c, tc + dy) - channel_x(c, tc - dy),
                          channel_x(c, tc + dz) - channel_x(c, tc - dz));
    return diff / (2.0 * spacing);
  };

  for (int j = 0; j < height; ++j) {
    for (int i = 0; i < width; ++i) {
      const glm::dvec2 ndc((i + 0.5) / width * 2.0 - 1.0, (j + 0.5) / height * 2.0 - 1.0);
      glm::dvec3 origin;
      glm::dvec3 dir;
      if (perspective) {
        origin = eye;
        dir = glm::normalize(fwd + right * (ndc.x * half.x) + up * (ndc.y * half.y));
      } else {
        origin = eye + right * (ndc.x * half.x) + up * (ndc.y * half.y);
        dir = fwd;
      }
      double t_near = -std::numeric_limits<double>::infinity();
      double t_far = std::numeric_limits<double>::infinity();
      auto slab = [&](glm::dvec3 o, glm::dvec3 d, glm::dvec3 box_lo, glm::dvec3 box_hi) {
        for (int a = 0; a < 3; ++a) {
          const double inv = 1.0 / d[a];
          const double t0 = (box_lo[a] - o[a]) * inv;
          const double t1 = (box_hi[a] - o[a]) * inv;
          t_near = std::max(t_near, std::min(t0, t1));
          t_far = std::min(t_far, std::max(t0, t1));
        }
      };
      slab(origin, dir, lo, hi);
      slab(clip_from_world * origin, clip_from_world * dir, clip_lo, clip_hi);
      if (perspective) t_near = std::max(t_near, 0.0);
      glm::dvec4 acc(0.0);
      if (t_far > t_near) {
        const double span = t_far - t_near;
        std::vector<double> t_max(tfs.size(), 0.0);
        std::vector<double> sel_max(tfs.size(), 0.0);
        std::vector<double> x_max(tfs.size(), -1.0);  // refine_mip: the maximum of x and where it is
        std::vector<double> s_best(tfs.size(), 0.0);
        for (int s_i = 0; s_i < max_steps; ++s_i) {
          const double s = (s_i + 0.5) * step;
          if (s >= span) break;
          const glm::dvec3 p = origin + dir * (t_near + s);
          const glm::dvec3 tc = p / extent + 0.5;
          if (aux) {
            double keep = 1.0;
            double shade_sum = 0.0;
            double a_sum = 0.0;
            for (std::size_t c = 0; c < tfs.size(); ++c) {
              const glm::dvec3 grad = gradient(c, tc);
              const double t = tf_value(tfs[c], channel_x(c, tc), glm::length(grad));
              if (t <= 0.0) continue;
              const double a = tf_alpha(tfs[c], t, step_ratio) * tfs[c].params.alpha;
              const double len = glm::length(grad);
              double shade = 1.0;
              if (len > 1e-6) {
                const double d = std::abs(glm::dot(grad / len, -dir));
                shade = d + 0.5 * pow_safe(d, tfs[c].params.shininess);
              }
              shade_sum += a * shade;
              a_sum += a;
              keep *= 1.0 - a;
            }
            const double a_step = 1.0 - keep;
            if (a_step > 0.0) {
              const double w = (1.0 - acc.y) * a_step;
              const double d01 = std::clamp((glm::dot(p - eye, fwd) - depth_near) / std::max(depth_far - depth_near, 1e-6), 0.0, 1.0);
              acc.x += w * shade_sum / a_sum;
              acc.y += w;
              acc.z += w * d01;
              if (acc.y >= 0.995) break;
            }
            continue;
          }
          if (refine_mip) {
            for (std::size_t c = 0; c < tfs.size(); ++c) {
              const double x = channel_x(c, tc);
              if (x > x_max[c]) {
                x_max[c] = x;
                s_best[c] = s;
              }
            }
            continue;
          }
          if (mip) {
            for (std::size_t c = 0; c < tfs.size(); ++c) {
              const double g = tfs[c].boundary ? glm::length(gradient(c, tc)) : 0.0;
              const double t = tf_value(tfs[c], channel_x(c, tc), g);
              t_max[c] = std::max(t_max[c], t);
              if (t > 0.0) sel_max[c] = std::max(sel_max[c], t * selection_u(c, tc));
            }
            continue;
          }
          glm::dvec3 rgb(0.0);
          double keep = 1.0;
          for (std::size_t c = 0; c < tfs.size(); ++c) {
            const bool shade = tfs[c].params.shading && tfs[c].params.shading_strength > 0.0f;
            const glm::dvec3 grad = (tfs[c].boundary || shade) ? gradient(c, tc) : glm::dvec3(0.0);
            const double t = tf_value(tfs[c], channel_x(c, tc), glm::length(grad));
            if (t <= 0.0) continue;
            const double a = tf_alpha(tfs[c], t, step_ratio) * tfs[c].params.alpha;
            const glm::dvec3 color = glm::mix(tfs[c].color, tints[c], selection_u(c, tc));
            rgb += color * (tfs[c].params.luminance * a * t * tf_shade(tfs[c], grad, -dir));
            keep *= 1.0 - a;
          }
          const double a_step = 1.0 - keep;
          if (a_step > 0.0) {
            if (depth_cue > 0.0) {
              const double d01 = std::clamp((glm::dot(p - eye, fwd) - depth_near) / std::max(depth_far - depth_near, 1e-6), 0.0, 1.0);
              rgb = glm::mix(rgb, bg * a_step, depth_cue * d01);
            }
            acc += glm::dvec4((1.0 - acc.a) * rgb, (1.0 - acc.a) * a_step);
            if (acc.a >= 0.995) break;
          }
        }
        if (refine_mip) {
          for (std::size_t c = 0; c < tfs.size(); ++c) {
            if (x_max[c] < 0.0 || tf_value(tfs[c], x_max[c], 0.0) <= 0.0) continue;
            double centre = s_best[c];
            double h = 0.5 * step;
            for (int level = 0; level < kMipRefineLevels; ++level) {
              double best = centre;
              for (const double s : {std::max(centre - h, 0.0), std::min(centre + h, span)}) {
                const double x = channel_x(c, (origin + dir * (t_near + s)) / extent + 0.5);
                if (x > x_max[c]) {
                  x_max[c] = x;
                  best = s;
                }
              }
              centre = best;
              h *= 0.5;
            }
            t_max[c] = tf_value(tfs[c], x_max[c], 0.0);
          }
        }
        if (mip && scene.view.colormap != core::Colormap::kNone && !tfs.empty()) {
          const double v = t_max[0];
          acc = glm::dvec4(reference_colormap(scene.view.colormap, v), v > 0.0 ? 1.0 : 0.0);
        } else if (mip) {
          for (std::size_t c = 0; c < tfs.size(); ++c) {
            const auto& p = tfs[c].params;
            const glm::dvec3 color = tfs[c].color * (t_max[c] - sel_max[c]) + tints[c] * sel_max[c];
            acc += glm::dvec4(color * static_cast<double>(p.luminance * p.alpha), 0.0);
            acc.a = std::max(acc.a, p.alpha * t_max[c]);
          }
        }
      }
      image[static_cast<std::size_t>(j) * width + i] = acc;
    }
  }
  return image;
}

}  // namespace

glm::dvec3 reference_selection_tint(glm::dvec3 rgb) {
  const double hi = std::max({rgb.r, rgb.g, rgb.b});
  const double lo = std::min({rgb.r, rgb.g, rgb.b});
  const double range = hi - lo;
  double hue = 0.0;  // degrees
  if (range > 0.0) {
    if (hi == rgb.r) {
      hue = 60.0 * std::fmod((rgb.g - rgb.b) / range + 6.0, 6.0);
    } else if (hi == rgb.g) {
      hue = 60.0 * ((rgb.b - rgb.r) / range + 2.0);
    } else {
      hue = 60.0 * ((rgb.r - rgb.g) / range + 4.0);
    }
  }
  const double opposite = std::fmod(hue + 180.0, 360.0);
  // HSV (opposite, 1, 1) to RGB.
  auto channel = [&](double n) {
    const double k = std::fmod(n + opposite / 60.0, 6.0);
    return 1.0 - std::max(0.0, std::min({k, 4.0 - k, 1.0}));
  };
  return {channel(5.0), channel(3.0), channel(1.0)};
}

namespace {

using Image = std::vector<glm::dvec4>;

// Bilinear sample of a w x h image at texture coordinate uv, clamp to edge (GL conventions).
glm::dvec4 sample_bilinear(const Image& img, int w, int h, glm::dvec2 uv) {
  const double u = uv.x * w - 0.5;
  const double v = uv.y * h - 0.5;
  const double fu = std::floor(u);
  const double fv = std::floor(v);
  const double a = u - fu;
  const double b = v - fv;
  auto at = [&](double x, double y) {
    const int xi = std::clamp(static_cast<int>(x), 0, w - 1);
    const int yi = std::clamp(static_cast<int>(y), 0, h - 1);
    return img[static_cast<std::size_t>(yi) * w + xi];
  };
  const double x0 = std::clamp(fu, -1.0, static_cast<double>(w));
  const double y0 = std::clamp(fv, -1.0, static_cast<double>(h));
  return (1 - a) * (1 - b) * at(x0, y0) + a * (1 - b) * at(x0 + 1, y0) + (1 - a) * b * at(x0, y0 + 1) +
         a * b * at(x0 + 1, y0 + 1);
}

struct Level {
  int w = 0;
  int h = 0;
  Image pixels;
};

// Levels 1..count: 2x2 box means, sizes halved and rounded down (at least 1).
std::vector<Level> pyramid(const Image& image, int width, int height, int count) {
  std::vector<Level> levels;
  const Image* from = &image;
  int fw = width;
  for (int k = 1; k <= count; ++k) {
    Level l;
    l.w = std::max(1, width >> k);
    l.h = std::max(1, height >> k);
    l.pixels.resize(static_cast<std::size_t>(l.w) * l.h);
    for (int y = 0; y < l.h; ++y) {
      for (int x = 0; x < l.w; ++x) {
        glm::dvec4 sum(0.0);
        for (int dy = 0; dy < 2; ++dy) {
          for (int dx = 0; dx < 2; ++dx) sum += (*from)[static_cast<std::size_t>(2 * y + dy) * fw + (2 * x + dx)];
        }
        l.pixels[static_cast<std::size_t>(y) * l.w + x] = 0.25 * sum;
      }
    }
    levels.push_back(std::move(l));
    from = &levels.back().pixels;
    fw = levels.back().w;
  }
  return levels;
}

// SPEC §4 in one pass: scale-space equalization, then gamma and luminance.
Image tone_pass(const Image& image, int width, int height, const core::ToneParams& tone) {
  static constexpr double kWeights[5] = {0.43, 0.26, 0.17, 0.10, 0.04};
  constexpr double kFloor = 1.0 / 255.0;
  const double t = tone.equalization;
  std::vector<Level> levels;
  if (t > 0.0) levels = pyramid(image, width, height, 5);
  Image out(image.size());
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      const std::size_t i = static_cast<std::size_t>(y) * width + x;
      glm::dvec3 c(image[i]);
      if (t > 0.0) {
        const glm::dvec2 uv((x + 0.5) / width, (y + 0.5) / height);
        glm::dvec3 eq(0.0);
        for (int k = 0; k < 5; ++k) {
          const auto& l = levels[static_cast<std::size_t>(k)];
          eq += kWeights[k] * c / (glm::dvec3(sample_bilinear(l.pixels, l.w, l.h, uv)) + kFloor);
        }
        const glm::dvec3 e = glm::mix(c, eq, t);
        c = glm::mix(e, e / (e + 1.0), t);
      }
      out[i] = glm::dvec4(tone_map(c, tone), image[i].a);
    }
  }
  return out;
}

// Premultiplied src into dst: added (composite) or "over" (layered); alpha always "over".
void blend_into(Image& dst, const Image& src, core::ChannelMix mix) {
  for (std::size_t p = 0; p < dst.size(); ++p) {
    const double a = src[p].a;
    const double keep = mix == core::ChannelMix::kComposite ? 1.0 : 1.0 - a;
    dst[p] = glm::dvec4(glm::dvec3(src[p]) + glm::dvec3(dst[p]) * keep, a + dst[p].a * (1.0 - a));
  }
}

bool cast_visible(const core::Scene& scene, std::size_t c) { return scene.channels[c].visible && scene.channels[c].alpha > 0.0f; }

}  // namespace

ReferenceImage render_reference(const core::Timepoint& timepoint, const core::Scene& scene, int width, int height,
                                const ReferenceOverlays* overlays) {
  ReferenceImage out;
  out.width = width;
  out.height = height;
  const std::size_t pixels = static_cast<std::size_t>(width) * height;
  out.rgba.assign(pixels * 4, 0);
  std::vector<std::size_t> visible;
  for (std::size_t c = 0; c < timepoint.channels.size(); ++c) {
    if (cast_visible(scene, c)) visible.push_back(c);
  }
  const bool mip = scene.view.mode == core::RenderMode::kMip;
  const bool colormapped = mip && scene.view.colormap != core::Colormap::kNone;
  if (scene.view.channel_mix == core::ChannelMix::kDepth || visible.empty() || colormapped) {
    out.premultiplied = cast_channels(timepoint, scene, width, height, visible, overlays);
  } else {
    // SPEC §3: groups render within (their mode, then their tone) and combine with the view mode;
    // a channel in no group is a group of its own with the channel's tone.
    out.premultiplied.assign(pixels, glm::dvec4(0.0));
    std::vector<bool> done(scene.groups.size(), false);
    for (std::size_t c = 0; c < timepoint.channels.size(); ++c) {
      const core::ChannelGroup* group = nullptr;
      std::size_t gi = 0;
      for (; gi < scene.groups.size(); ++gi) {
        const auto& members = scene.groups[gi].channels;
        if (std::find(members.begin(), members.end(), static_cast<int>(c)) != members.end()) {
          group = &scene.groups[gi];
          break;
        }
      }
      if (group == nullptr) {
        if (!cast_visible(scene, c)) continue;
        const Image layer = tone_pass(cast_channels(timepoint, scene, width, height, {c}, overlays), width, height, scene.channels[c].tone);
        blend_into(out.premultiplied, layer, scene.view.channel_mix);
        continue;
      }
      if (done[gi]) continue;
      done[gi] = true;
      std::vector<std::size_t> members;
      for (int m : group->channels) {
        if (cast_visible(scene, static_cast<std::size_t>(m))) members.push_back(static_cast<std::size_t>(m));
      }
      if (members.empty()) continue;
      Image group_image;
      if (group->mix == core::ChannelMix::kDepth) {
        group_image = cast_channels(timepoint, scene, width, height, members, overlays);
      } else {
        group_image.assign(pixels, glm::dvec4(0.0));
        for (std::size_t m : members) {
          blend_into(group_image,
                     tone_pass(cast_channels(timepoint, scene, width, height, {m}, overlays), width, height, scene.channels[m].tone),
                     group->mix);
        }
      }
      blend_into(out.premultiplied, tone_pass(group_image, width, height, group->tone), scene.view.channel_mix);
    }
  }
  const Image view = tone_pass(out.premultiplied, width, height, scene.view.tone);
  out.toned = view;
  // SPEC §4 overlays (brightness only), from the overlay pass over every visible channel.
  const double shading_overlay = mip ? scene.view.shading_overlay : 0.0;
  const double shadow_overlay = scene.view.shadow_overlay;
  Image aux;
  Level blur;
  glm::dvec2 offset(0.0);
  if ((shading_overlay > 0.0 || shadow_overlay > 0.0) && !visible.empty()) {
    aux = cast_channels(timepoint, scene, width, height, visible, nullptr, true);
    if (shadow_overlay > 0.0) {
      blur = pyramid(aux, width, height, 2).back();
      // toward the light by 4 pixels (the blur's scale); the GPU gets float angles.
      const double a = glm::radians(static_cast<double>(scene.view.shadow_direction_deg));
      offset = glm::dvec2(static_cast<float>(std::cos(a)), static_cast<float>(std::sin(a))) * 4.0 /
               glm::dvec2(width, height);
    }
  }
  const glm::dvec3 bg(scene.view.background);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      const std::size_t p = static_cast<std::size_t>(y) * width + x;
      const glm::dvec4& acc = view[p];
      double k = 1.0;
      if (!aux.empty() && aux[p].y > 1e-4) {
        if (shading_overlay > 0.0) k *= glm::mix(1.0, aux[p].x / aux[p].y, shading_overlay);
        if (shadow_overlay > 0.0) {
          const glm::dvec4 b = sample_bilinear(blur.pixels, blur.w, blur.h, glm::dvec2((x + 0.5) / width, (y + 0.5) / height) + offset);
          if (b.y > 1e-4) k *= 1.0 - shadow_overlay * std::clamp((aux[p].z / aux[p].y - b.z / b.y) * 20.0, 0.0, 1.0);
        }
      }
      const glm::dvec3 rgb = glm::clamp(glm::dvec3(acc) * k + (1.0 - std::clamp(acc.a, 0.0, 1.0)) * bg, 0.0, 1.0);
      for (int c = 0; c < 3; ++c) out.rgba[p * 4 + c] = static_cast<std::uint8_t>(std::lround(rgb[c] * 255.0));
      out.rgba[p * 4 + 3] = 255;
    }
  }
  return out;
}

ImageDiff compare_rgba8(const std::vector<std::uint8_t>& a, const std::vector<std::uint8_t>& b, int threshold) {
  ImageDiff d;
  const std::size_t n = std::min(a.size(), b.size()) / 4;
  double sum = 0.0;
  double sq = 0.0;
  std::size_t over = 0;
  for (std::size_t i = 0; i < n; ++i) {
    for (int k = 0; k < 3; ++k) {
      const double e = std::abs(static_cast<double>(a[i * 4 + k]) - static_cast<double>(b[i * 4 + k]));
      sum += e;
      sq += e * e;
      d.max_abs = std::max(d.max_abs, e);
      if (e > threshold) ++over;
    }
  }
  const double count = std::max<double>(1.0, 3.0 * n);
  d.mean_abs = sum / count;
  const double mse = sq / count;
  d.psnr_db = mse > 0.0 ? 10.0 * std::log10(255.0 * 255.0 / mse) : std::numeric_limits<double>::infinity();
  d.fraction_over = over / count;
  return d;
}

}  // namespace fluocast::reference
