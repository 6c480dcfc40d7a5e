#include "core/demo_dataset.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <vector>

#include <glm/geometric.hpp>

namespace fluocast::core {

namespace {

constexpr double kMaxValue = 4095.0;  // 12 significant bits stored in 16

// Small counter-based generator: identical streams on every platform and standard library.
class SplitMix {
 public:
  explicit SplitMix(std::uint64_t seed) : state_(seed) {}
  std::uint64_t next() {
    std::uint64_t z = (state_ += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
  }
  double uniform() { return static_cast<double>(next() >> 11) * (1.0 / 9007199254740992.0); }
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  double normal() {  // Box-Muller
    const double u1 = std::max(uniform(), 1e-12);
    const double u2 = uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2);
  }

 private:
  std::uint64_t state_;
};

struct Segment {
  glm::dvec3 a, b;  // µm
  double radius;
  double brightness;
};

// Accumulates max(signal) of a shape over the voxels of its bounding box.
class Canvas {
 public:
  Canvas(glm::ivec3 dims, glm::dvec3 spacing) : dims_(dims), spacing_(spacing), values_(count(dims), 0.0f) {}
  template <typename F>
  void splat(glm::dvec3 lo_um, glm::dvec3 hi_um, F&& value_at) {
    const glm::ivec3 lo = glm::max(glm::ivec3(glm::floor(lo_um / spacing_)), glm::ivec3(0));
    const glm::ivec3 hi = glm::min(glm::ivec3(glm::ceil(hi_um / spacing_)), dims_ - 1);
    for (int z = lo.z; z <= hi.z; ++z)
      for (int y = lo.y; y <= hi.y; ++y)
        for (int x = lo.x; x <= hi.x; ++x) {
          const glm::dvec3 p = (glm::dvec3(x, y, z) + 0.5) * spacing_;
          const float v = static_cast<float>(value_at(p));
          float& dst = values_[(static_cast<std::size_t>(z) * dims_.y + y) * dims_.x + x];
          dst = std::max(dst, v);
        }
  }
  std::vector<float>& values() { return values_; }

 private:
  static std::size_t count(glm::ivec3 d) { return static_cast<std::size_t>(d.x) * d.y * d.z; }
  glm::ivec3 dims_;
  glm::dvec3 spacing_;
  std::vector<float> values_;
};

double distance_to_segment(glm::dvec3 p, const Segment& s) {
  const glm::dvec3 ab = s.b - s.a;
  const double t = std::clamp(glm::dot(p - s.a, ab) / std::max(glm::dot(ab, ab), 1e-12), 0.0, 1.0);
  return glm::length(p - (s.a + t * ab));
}

void grow_neurites(SplitMix& rng, glm::dvec3 extent, std::vector<Segment>& out) {
  struct Tip { glm::dvec3 pos, dir; double radius; int depth; };
  std::vector<Tip> tips;
  for (int root = 0; root < 3; ++root) {
    glm::dvec3 pos{rng.uniform(0.1, 0.3) * extent.x, rng.uniform(0.2, 0.8) * extent.y, rng.uniform(0.3, 0.7) * extent.z};
    tips.push_back({pos, glm::normalize(glm::dvec3(1.0, rng.uniform(-0.4, 0.4), rng.uniform(-0.1, 0.1))), 1.6, 0});
  }
  const double step = std::max(extent.x, extent.y) / 24.0;
  while (!tips.empty() && out.size() < 400) {
    Tip tip = tips.back();
    tips.pop_back();
    for (int i = 0; i < 10; ++i) {
      glm::dvec3 jitter{rng.normal() * 0.25, rng.normal() * 0.25, rng.normal() * 0.08};
      tip.dir = glm::normalize(tip.dir + jitter);
      glm::dvec3 next = tip.pos + tip.dir * step;
      if (next.z < 0.1 * extent.z || next.z > 0.9 * extent.z) tip.dir.z = -tip.dir.z;
      next = glm::clamp(next, glm::dvec3(0.0), extent);
      out.push_back({tip.pos, next, tip.radius, rng.uniform(0.55, 0.95)});
      tip.pos = next;
      if (tip.depth < 3 && rng.uniform() < 0.22) {
        const glm::dvec3 side = glm::normalize(glm::cross(tip.dir, glm::dvec3(0, 0, 1)));
        const double sign = rng.uniform() < 0.5 ? -1.0 : 1.0;
        tips.push_back({tip.pos, glm::normalize(tip.dir + side * sign * 0.9), tip.radius * 0.7, tip.depth + 1});
      }
    }
  }
}

}  // namespace

std::shared_ptr<Dataset> make_demo_dataset(const DemoOptions& options) {
  const glm::ivec3 dims = options.dims;
  const glm::dvec3 spacing = options.voxel_size_um;
  const glm::dvec3 extent = glm::dvec3(dims) * spacing;
  SplitMix rng(options.seed);

  // Channel 0: branching tubes with a Gaussian cross-section.
  Canvas neurites(dims, spacing);
  std::vector<Segment> segments;
  grow_neurites(rng, extent, segments);
  for (const Segment& s : segments) {
    const double reach = s.radius * 3.0;
    neurites.splat(glm::min(s.a, s.b) - reach, glm::max(s.a, s.b) + reach, [&](glm::dvec3 p) {
      const double d = distance_to_segment(p, s) / s.radius;
      return s.brightness * std::exp(-0.5 * d * d);
    });
  }

  // Channel 1: nuclei, ellipsoids with a bright rim-less interior and soft edges.
  Canvas nuclei(dims, spacing);
  const int nucleus_count = std::max(4, static_cast<int>(extent.x * extent.y / 450.0));
  for (int i = 0; i < nucleus_count; ++i) {
    const glm::dvec3 c{rng.uniform(0.05, 0.95) * extent.x, rng.uniform(0.05, 0.95) * extent.y,
                       rng.uniform(0.25, 0.75) * extent.z};
    const glm::dvec3 r{rng.uniform(3.0, 6.0), rng.uniform(3.0, 6.0), rng.uniform(3.0, 5.0)};
    const double brightness = rng.uniform(0.45, 0.9);
    nuclei.splat(c - r * 1.5, c + r * 1.5, [&](glm::dvec3 p) {
      const double q = glm::length((p - c) / r);
      return brightness / (1.0 + std::exp((q - 1.0) * 12.0));
    });
  }

  // Channel 2: a striated muscle band along x, sarcomere period ~2.5 µm.
  Canvas muscle(dims, spacing);
  const double band_y = 0.72 * extent.y;
  const double band_width = 0.09 * extent.y;
  const double band_z = 0.5 * extent.z;
  muscle.splat(glm::dvec3(0.0), extent, [&](glm::dvec3 p) {
    const double wave = band_y + 0.05 * extent.y * std::sin(p.x / extent.x * 2.0 * std::numbers::pi);
    const double dy = (p.y - wave) / band_width;
    const double dz = (p.z - band_z) / (0.3 * extent.z);
    const double envelope = std::exp(-0.5 * (dy * dy + dz * dz) * 2.0);
    const double striation = 0.55 + 0.45 * std::cos(2.0 * std::numbers::pi * p.x / 2.5);
    return 0.8 * envelope * striation;
  });

  DatasetInfo info;
  info.name = "demo";
  info.format = "demo";
  info.dims = dims;
  info.channel_count = 3;
  info.timepoint_count = 1;
  info.type = DataType::kU16;
  info.significant_bits = 12;
  info.voxel_size_um = spacing;
  info.voxel_size_from_file = true;
  info.channels = {
      {"neurites (GFP)", 488.0, 510.0, color_for_excitation(488.0)},
      {"nuclei (DAPI)", 405.0, 461.0, color_for_excitation(405.0)},
      {"muscle (phalloidin-568)", 561.0, 600.0, color_for_excitation(561.0)},
  };

  auto timepoint = std::make_shared<Timepoint>();
  std::vector<float>* sources[3] = {&neurites.values(), &nuclei.values(), &muscle.values()};
  for (int c = 0; c < 3; ++c) {
    auto volume = std::make_shared<Volume>(dims, DataType::kU16, spacing);
    auto out = volume->as<std::uint16_t>();
    const std::vector<float>& signal = *sources[c];
    SplitMix noise(options.seed * 31u + static_cast<std::uint32_t>(c) + 1u);
    for (int z = 0; z < dims.z; ++z) {
      const double attenuation = std::exp(-0.9 * z / std::max(dims.z - 1, 1));  // light lost with depth
      for (int y = 0; y < dims.y; ++y)
        for (int x = 0; x < dims.x; ++x) {
          const std::size_t i = volume->index(x, y, z);
          double photons = 60.0 + signal[i] * attenuation * 3600.0;  // dark offset + signal
          if (options.noise) photons += std::sqrt(photons) * noise.normal();  // shot noise (Gaussian approx.)
          out[i] = static_cast<std::uint16_t>(std::clamp(std::round(photons), 0.0, kMaxValue));
        }
    }
    volume->set_significant_bits(12);
    volume->compute_range();
    timepoint->channels.push_back(std::move(volume));
  }
  return Dataset::from_timepoints(std::move(info), {std::move(timepoint)});
}

}  // namespace fluocast::core
