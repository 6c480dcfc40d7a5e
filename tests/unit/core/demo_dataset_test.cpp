#include <gtest/gtest.h>

#include <algorithm>
#include <numeric>

#include "core/demo_dataset.hpp"

namespace fluocast::core {
namespace {

std::shared_ptr<const Timepoint> load(Dataset& dataset) {
  auto tp = dataset.timepoint(0);
  EXPECT_TRUE(tp);
  return tp.value();
}

TEST(DemoDataset, HasDocumentedShapeMetadataAndTwelveBits) {
  auto dataset = make_demo_dataset({.dims = {64, 48, 16}});
  const DatasetInfo& info = dataset->info();
  EXPECT_EQ(info.dims, glm::ivec3(64, 48, 16));
  EXPECT_EQ(info.channel_count, 3);
  EXPECT_EQ(info.timepoint_count, 1);
  EXPECT_EQ(info.type, DataType::kU16);
  EXPECT_EQ(info.significant_bits, 12);
  EXPECT_DOUBLE_EQ(info.voxel_size_um.z, 1.2);
  ASSERT_EQ(info.channels.size(), 3u);
  EXPECT_EQ(info.channels[0].color, glm::vec3(0, 1, 0));  // 488 nm excitation -> green
  auto tp = load(*dataset);
  ASSERT_EQ(tp->channels.size(), 3u);
  for (const auto& volume : tp->channels) {
    EXPECT_LE(volume->max_value(), 4095.0);
    EXPECT_GT(volume->max_value(), 1000.0);  // real signal, not just the dark offset
    EXPECT_EQ(volume->significant_bits(), 12);
    EXPECT_DOUBLE_EQ(volume->spacing_um().x, 0.4);
  }
  EXPECT_FALSE(dataset->timepoint(1));
}

TEST(DemoDataset, IsDeterministicAndSeedDependent) {
  auto a = load(*make_demo_dataset({.dims = {32, 32, 8}}));
  auto b = load(*make_demo_dataset({.dims = {32, 32, 8}}));
  auto c = load(*make_demo_dataset({.dims = {32, 32, 8}, .seed = 7}));
  for (int ch = 0; ch < 3; ++ch) {
    auto va = a->channels[ch]->as<const std::uint16_t>();
    auto vb = b->channels[ch]->as<const std::uint16_t>();
    EXPECT_TRUE(std::equal(va.begin(), va.end(), vb.begin()));
  }
  auto v0 = a->channels[0]->as<const std::uint16_t>();
  auto w0 = c->channels[0]->as<const std::uint16_t>();
  EXPECT_FALSE(std::equal(v0.begin(), v0.end(), w0.begin()));
}

TEST(DemoDataset, SignalIsSparseAndDimsWithDepth) {
  auto tp = load(*make_demo_dataset({.dims = {64, 64, 16}, .noise = false}));
  const Volume& nuclei = *tp->channels[1];
  // Most voxels are background (dark offset 60), structures are a minority.
  const auto values = nuclei.as<const std::uint16_t>();
  const auto bright = std::count_if(values.begin(), values.end(), [](std::uint16_t v) { return v > 600; });
  EXPECT_GT(bright, 0);
  EXPECT_LT(bright, static_cast<long>(values.size() / 2));
  // Attenuation: the muscle band (symmetric in z around the middle) is dimmer deeper in.
  const Volume& muscle = *tp->channels[2];
  double shallow = 0, deep = 0;
  for (int y = 0; y < 64; ++y)
    for (int x = 0; x < 64; ++x) {
      shallow += muscle.raw(x, y, 5);
      deep += muscle.raw(x, y, 10);
    }
  EXPECT_GT(shallow, deep);
}

}  // namespace
}  // namespace fluocast::core
