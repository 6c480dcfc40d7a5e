// Data-derived default low thresholds (noise floor) for new scenes.
#include "render/default_scene.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

#include "core/demo_dataset.hpp"

namespace fluocast::render {
namespace {

std::shared_ptr<core::Volume> noisy_cube(double background, double sigma, std::uint16_t bright) {
  auto v = std::make_shared<core::Volume>(glm::ivec3{32, 32, 16}, core::DataType::kU16);
  auto data = v->as<std::uint16_t>();
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(background, sigma);
  for (int z = 0; z < 16; ++z)
    for (int y = 0; y < 32; ++y)
      for (int x = 0; x < 32; ++x) {
        const bool inside = x >= 8 && x < 16 && y >= 8 && y < 16 && z >= 4 && z < 8;
        data[v->index(x, y, z)] = inside ? bright : static_cast<std::uint16_t>(std::clamp(std::round(noise(rng)), 0.0, 4095.0));
      }
  data[0] = 4095;  // 12 significant bits
  v->compute_range();
  return v;
}

TEST(NoiseFloorThreshold, SitsAboveTheBackgroundNoiseAndBelowTheSignal) {
  auto v = noisy_cube(100.0, 10.0, 2000);
  const float low = noise_floor_threshold(*v);
  const double scale = v->intensity_scale();
  const double background_x = scale * 100.0 / 65535.0;
  const double sigma_x = scale * 10.0 / 65535.0;
  EXPECT_GT(low, background_x + 3.0 * sigma_x);
  EXPECT_LT(low, background_x + 5.5 * sigma_x);
  EXPECT_LT(low, scale * 2000.0 / 65535.0);
  // Almost every background voxel falls below the threshold.
  std::size_t above = 0;
  std::size_t background = 0;
  for (int z = 0; z < 16; ++z)
    for (int y = 0; y < 32; ++y)
      for (int x = 0; x < 32; ++x) {
        const bool inside = x >= 8 && x < 16 && y >= 8 && y < 16 && z >= 4 && z < 8;
        if (inside) continue;
        ++background;
        if (scale * v->normalized(x, y, z) >= low) ++above;
      }
  EXPECT_LT(static_cast<double>(above) / background, 0.002);
}

// A streamed channel (issue #9) whose reads are counted: voxel reads would be file reads each.
class CountingSource final : public core::VoxelSource {
 public:
  explicit CountingSource(std::shared_ptr<const core::Volume> dense) : dense_(std::move(dense)) {}
  core::Status read_box(glm::ivec3 origin, glm::ivec3 size, std::span<std::byte> out) const override {
    ++reads;
    return dense_->read_box(origin, size, out);
  }
  mutable std::size_t reads = 0;

 private:
  std::shared_ptr<const core::Volume> dense_;
};

TEST(NoiseFloorThreshold, AStreamedChannelGivesTheSameThresholdReadingAPlaneAtATime) {
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(300.0, 40.0);
  auto big = std::make_shared<core::Volume>(glm::ivec3{160, 160, 100}, core::DataType::kU16);  // 2.56 M: every 2nd voxel
  for (auto& v : big->as<std::uint16_t>()) v = static_cast<std::uint16_t>(std::clamp(std::round(noise(rng)), 0.0, 4095.0));
  big->as<std::uint16_t>()[12345] = 3000;
  big->compute_range();
  auto thin = std::make_shared<core::Volume>(glm::ivec3{2, 1, 2600000}, core::DataType::kU8);  // stride 2 > a plane: planes skipped
  for (auto& v : thin->as<std::uint8_t>()) v = static_cast<std::uint8_t>(std::clamp(std::round(noise(rng) / 8.0), 0.0, 255.0));
  thin->compute_range();
  for (const auto& dense : {noisy_cube(100.0, 10.0, 2000), big, thin}) {
    auto source = std::make_shared<CountingSource>(dense);
    auto streamed = core::Volume::streamed(dense->dims(), dense->type(), dense->spacing_um(), source);
    streamed.set_range(dense->min_value(), dense->max_value());
    EXPECT_EQ(noise_floor_threshold(streamed), noise_floor_threshold(*dense)) << "the same samples";
    EXPECT_LE(source->reads, static_cast<std::size_t>(dense->dims().z)) << "one read per plane at most";
  }
}

TEST(NoiseFloorThreshold, NeverHidesAWholeChannel) {
  auto constant = std::make_shared<core::Volume>(glm::ivec3{8, 8, 8}, core::DataType::kU8);
  for (auto& b : constant->as<std::uint8_t>()) b = 90;
  constant->compute_range();
  EXPECT_EQ(noise_floor_threshold(*constant), 0.0f);
  auto zero = std::make_shared<core::Volume>(glm::ivec3{4, 4, 4}, core::DataType::kU16);
  zero->compute_range();
  EXPECT_EQ(noise_floor_threshold(*zero), 0.0f);
  auto f = std::make_shared<core::Volume>(glm::ivec3{4, 4, 1}, core::DataType::kF32);
  auto fd = f->as<float>();
  for (std::size_t i = 0; i < fd.size(); ++i) fd[i] = i % 3 == 0 ? std::nanf("") : static_cast<float>(i);
  f->compute_range();
  const float low = noise_floor_threshold(*f);
  EXPECT_TRUE(std::isfinite(low));
  EXPECT_LE(low, 0.5f);
}

TEST(NoiseFloorThreshold, TheDemoOpensAboveItsNoiseFloor) {
  core::DemoOptions options;
  options.dims = {64, 64, 16};
  auto dataset = core::make_demo_dataset(options);
  auto tp = dataset->timepoint(0).value();
  core::Scene scene = make_default_scene(dataset->info(), 1.0);
  apply_noise_floor_thresholds(scene, *tp);
  for (std::size_t c = 0; c < scene.channels.size(); ++c) {
    const float low = scene.channels[c].low_threshold;
    const core::Volume& v = *tp->channels[c];
    std::size_t above = 0;
    for (int z = 0; z < 16; ++z)
      for (int y = 0; y < 64; ++y)
        for (int x = 0; x < 64; ++x) above += v.intensity_scale() * v.normalized(x, y, z) >= low ? 1 : 0;
    const double fraction = above / (64.0 * 64.0 * 16.0);
    std::printf("[noise floor] channel %zu: low threshold %.4f, %.1f %% of voxels above\n", c, low, 100.0 * fraction);
    EXPECT_GT(low, 0.015f) << "the demo's dark offset is about 0.016";
    EXPECT_LT(low, 0.1f);
    EXPECT_GT(fraction, 0.005) << "structure stays visible";
    EXPECT_LT(fraction, 0.6);
    EXPECT_TRUE(core::validate(scene.channels[c]));
  }
}

}  // namespace
}  // namespace fluocast::render
