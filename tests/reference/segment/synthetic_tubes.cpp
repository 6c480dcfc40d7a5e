#include "reference/segment/synthetic_tubes.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>

namespace fluocast::reference {

namespace {
// Integer hash → [-1, 1], stable across platforms.
double hash_noise(int x, int y, int z) {
  std::uint32_t h = static_cast<std::uint32_t>(x) * 73856093u ^ static_cast<std::uint32_t>(y) * 19349663u ^
                    static_cast<std::uint32_t>(z) * 83492791u;
  h ^= h >> 13;
  h *= 0x5bd1e995u;
  h ^= h >> 15;
  return (static_cast<double>(h & 0xffffu) / 65535.0) * 2.0 - 1.0;
}
}  // namespace

TubeVolume make_tube_volume(glm::ivec3 dims, const std::vector<Tube>& tubes, double bright, double dim, double noise,
                            bool sixteen_bit, glm::dvec3 spacing) {
  TubeVolume out;
  out.volume = core::Volume(dims, sixteen_bit ? core::DataType::kU16 : core::DataType::kU8, spacing);
  for (std::size_t t = 0; t < tubes.size(); ++t) out.truth.emplace_back(dims, core::DataType::kU8, spacing);
  const double full = sixteen_bit ? 4095.0 : 255.0;  // 12 significant bits for u16
  for (int z = 0; z < dims.z; ++z) {
    for (int y = 0; y < dims.y; ++y) {
      for (int x = 0; x < dims.x; ++x) {
        double v = dim;
        for (std::size_t t = 0; t < tubes.size(); ++t) {
          const Tube& tube = tubes[t];
          const double dx = x - tube.x;
          const double dz = z - tube.z;
          if (y >= tube.y0 && y <= tube.y1 && dx * dx + dz * dz <= tube.radius * tube.radius) {
            v = bright;
            out.truth[t].as<std::uint8_t>()[out.volume.index(x, y, z)] = 255;
          }
        }
        v = std::clamp(v + noise * hash_noise(x, y, z), 0.0, 1.0);
        const std::size_t i = out.volume.index(x, y, z);
        if (sixteen_bit) out.volume.as<std::uint16_t>()[i] = static_cast<std::uint16_t>(std::lround(v * full));
        else out.volume.as<std::uint8_t>()[i] = static_cast<std::uint8_t>(std::lround(v * full));
      }
    }
  }
  out.volume.compute_range();
  return out;
}

double mask_iou(const core::Volume& a, const core::Volume& b) {
  const auto va = a.as<const std::uint8_t>();
  const auto vb = b.as<const std::uint8_t>();
  std::size_t inter = 0;
  std::size_t uni = 0;
  for (std::size_t i = 0; i < va.size() && i < vb.size(); ++i) {
    const bool sa = va[i] >= 128;
    const bool sb = vb[i] >= 128;
    inter += sa && sb ? 1 : 0;
    uni += sa || sb ? 1 : 0;
  }
  return uni == 0 ? 1.0 : static_cast<double>(inter) / static_cast<double>(uni);
}

double selected_fraction(const core::Volume& mask, const core::Volume& truth) {
  const auto m = mask.as<const std::uint8_t>();
  const auto t = truth.as<const std::uint8_t>();
  std::size_t hit = 0;
  std::size_t total = 0;
  for (std::size_t i = 0; i < m.size() && i < t.size(); ++i) {
    if (t[i] < 128) continue;
    ++total;
    hit += m[i] >= 128 ? 1 : 0;
  }
  return total == 0 ? 0.0 : static_cast<double>(hit) / static_cast<double>(total);
}

std::size_t count_differing(const core::Volume& a, const core::Volume& b, int tolerance) {
  const auto va = a.as<const std::uint8_t>();
  const auto vb = b.as<const std::uint8_t>();
  std::size_t n = 0;
  for (std::size_t i = 0; i < va.size() && i < vb.size(); ++i) n += std::abs(int{va[i]} - int{vb[i]}) > tolerance ? 1 : 0;
  return n;
}

std::size_t count_selection_differing(const core::Volume& a, const core::Volume& b) {
  const auto va = a.as<const std::uint8_t>();
  const auto vb = b.as<const std::uint8_t>();
  std::size_t n = 0;
  for (std::size_t i = 0; i < va.size() && i < vb.size(); ++i) n += (va[i] >= 128) != (vb[i] >= 128) ? 1 : 0;
  return n;
}

}  // namespace fluocast::reference

#include "segment/view_projection.hpp"

namespace fluocast::reference {

segment::StrokeRequest stroke_over_voxels(const core::Volume& volume, core::StandardView view,
                                          core::Projection projection, segment::Viewport viewport,
                                          const std::vector<glm::dvec3>& voxels, segment::BrushSettings brush,
                                          segment::BrushType type) {
  segment::StrokeRequest r;
  r.type = type;
  r.brush = brush;
  r.viewport = viewport;
  const segment::VolumeFrame frame{volume.dims(), volume.spacing_um()};
  r.camera = core::standard_camera(view, frame.extent_um(), double(viewport.width) / viewport.height, projection);
  const segment::ViewProjection proj(r.camera, viewport);
  for (const auto& v : voxels) {
    const glm::dvec3 world = (v + 0.5) * frame.spacing_um - 0.5 * frame.extent_um();
    auto px = proj.to_pixel(world);
    if (!px) continue;
    r.points.push_back({{px->x / viewport.width, px->y / viewport.height}, 0.5});
  }
  return r;
}

}  // namespace fluocast::reference
