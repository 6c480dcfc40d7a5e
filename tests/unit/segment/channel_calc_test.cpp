// Channel calculations, selection extraction/deletion and mask statistics on tiny volumes.
#include <cmath>
#include <limits>

#include <gtest/gtest.h>

#include "segment/channel_calc.hpp"
#include "segment/mask_stats.hpp"

namespace fluocast::segment {
namespace {

core::Volume u8_volume(std::vector<std::uint8_t> values, glm::ivec3 dims) {
  core::Volume v(dims, core::DataType::kU8, {0.5, 0.5, 2.0});
  std::copy(values.begin(), values.end(), v.as<std::uint8_t>().begin());
  v.compute_range();
  return v;
}

TEST(ChannelCalc, ArithmeticOnNormalizedIntensities) {
  const auto a = u8_volume({0, 100, 200, 255}, {4, 1, 1});
  const auto b = u8_volume({0, 50, 100, 255}, {4, 1, 1});
  auto sum = calculate(ChannelOp::kAdd, a, &b);
  ASSERT_TRUE(sum.ok());
  EXPECT_EQ(sum->type(), core::DataType::kU8);
  EXPECT_EQ(sum->as<const std::uint8_t>()[1], 150);
  EXPECT_EQ(sum->as<const std::uint8_t>()[2], 255);  // saturates
  auto diff = calculate(ChannelOp::kSubtract, b, &a);
  ASSERT_TRUE(diff.ok());
  EXPECT_EQ(diff->as<const std::uint8_t>()[1], 0);  // clamps at 0
  auto mn = calculate(ChannelOp::kMin, a, &b);
  ASSERT_TRUE(mn.ok());
  EXPECT_EQ(mn->as<const std::uint8_t>()[2], 100);
  auto inv = calculate(ChannelOp::kInvert, a, nullptr);
  ASSERT_TRUE(inv.ok());
  EXPECT_EQ(inv->as<const std::uint8_t>()[0], 255);
  EXPECT_EQ(inv->as<const std::uint8_t>()[3], 0);
  EXPECT_EQ(inv->spacing_um(), a.spacing_um());
}

TEST(ChannelCalc, DivisionIsFloatAndGuardsZero) {
  const auto a = u8_volume({0, 100, 200, 255}, {4, 1, 1});
  const auto b = u8_volume({0, 50, 0, 255}, {4, 1, 1});
  auto q = calculate(ChannelOp::kDivide, a, &b);
  ASSERT_TRUE(q.ok());
  ASSERT_EQ(q->type(), core::DataType::kF32);
  const auto v = q->as<const float>();
  EXPECT_EQ(v[0], 0.0f);
  EXPECT_NEAR(v[1], 2.0f, 1e-6);
  EXPECT_EQ(v[2], 0.0f);  // B = 0 → 0, not Inf
  EXPECT_NEAR(v[3], 1.0f, 1e-6);
  for (float x : v) EXPECT_TRUE(std::isfinite(x));
}

TEST(ChannelCalc, TwelveBitDataIsScaledBeforeCombining) {
  core::Volume a({2, 1, 1}, core::DataType::kU16);
  a.as<std::uint16_t>()[0] = 4095;  // 12-bit full scale
  a.as<std::uint16_t>()[1] = 0;
  a.compute_range();
  const auto b = u8_volume({0, 255}, {2, 1, 1});
  auto m = calculate(ChannelOp::kMin, a, &b);
  ASSERT_TRUE(m.ok());
  EXPECT_EQ(m->as<const std::uint16_t>()[0], 0);
  auto s = calculate(ChannelOp::kAdd, a, &b);
  ASSERT_TRUE(s.ok());
  EXPECT_EQ(s->as<const std::uint16_t>()[0], 65535);
  EXPECT_EQ(s->as<const std::uint16_t>()[1], 65535);
}

TEST(ChannelCalc, NanFloatsReadAsZero) {
  core::Volume a({2, 1, 1}, core::DataType::kF32);
  a.as<float>()[0] = std::numeric_limits<float>::quiet_NaN();
  a.as<float>()[1] = 2.0f;
  a.compute_range();
  auto inv = calculate(ChannelOp::kInvert, a, nullptr);
  ASSERT_TRUE(inv.ok());
  EXPECT_EQ(inv->as<const float>()[0], 1.0f);
  EXPECT_EQ(inv->as<const float>()[1], 0.0f);
}

TEST(ChannelCalc, MismatchedOrMissingOperandsAreErrors) {
  const auto a = u8_volume({0, 1, 2, 3}, {4, 1, 1});
  const auto b = u8_volume({0, 1}, {2, 1, 1});
  auto r = calculate(ChannelOp::kAdd, a, &b);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, core::ErrorCode::kInvalidArgument);
  EXPECT_FALSE(calculate(ChannelOp::kDivide, a, nullptr).ok());
  EXPECT_FALSE(calculate(ChannelOp::kInvert, core::Volume{}, nullptr).ok());
}

TEST(Selection, ExtractAndDeleteSplitTheChannel) {
  const auto channel = u8_volume({10, 20, 30, 40}, {4, 1, 1});
  const auto mask = u8_volume({255, 127, 128, 0}, {4, 1, 1});
  auto kept = extract_selection(channel, mask);
  auto rest = delete_selection(channel, mask);
  ASSERT_TRUE(kept.ok());
  ASSERT_TRUE(rest.ok());
  const std::vector<std::uint8_t> k(kept->as<const std::uint8_t>().begin(), kept->as<const std::uint8_t>().end());
  const std::vector<std::uint8_t> d(rest->as<const std::uint8_t>().begin(), rest->as<const std::uint8_t>().end());
  EXPECT_EQ(k, (std::vector<std::uint8_t>{10, 0, 30, 0}));
  EXPECT_EQ(d, (std::vector<std::uint8_t>{0, 20, 0, 40}));
  EXPECT_FALSE(extract_selection(channel, u8_volume({1, 2}, {2, 1, 1})).ok());
}

TEST(MaskStats, CountsBoundsVolumeAndMeanIntensity) {
  const auto channel = u8_volume({0, 51, 102, 255, 0, 0, 0, 0}, {2, 2, 2});
  const auto mask = u8_volume({0, 255, 200, 0, 0, 0, 0, 128}, {2, 2, 2});
  auto s = compute_mask_stats(mask, &channel);
  ASSERT_TRUE(s.ok());
  EXPECT_EQ(s->selected_voxels, 3u);
  EXPECT_EQ(s->bbox_lo, glm::ivec3(0, 0, 0));
  EXPECT_EQ(s->bbox_hi, glm::ivec3(1, 1, 1));
  EXPECT_DOUBLE_EQ(s->selected_volume_um3, 3 * 0.5 * 0.5 * 2.0);
  EXPECT_NEAR(s->mask_sum, (255 + 200 + 128) / 255.0, 1e-12);
  EXPECT_NEAR(s->mean_intensity, (0.2 + 0.4 + 0.0) / 3.0, 1e-12);
  auto empty = compute_mask_stats(u8_volume({0, 0}, {2, 1, 1}));
  ASSERT_TRUE(empty.ok());
  EXPECT_TRUE(empty->empty());
  EXPECT_FALSE(compute_mask_stats(u8_volume({0, 0}, {2, 1, 1}), &channel).ok());
  auto bin = binarize_mask(mask);
  ASSERT_TRUE(bin.ok());
  EXPECT_EQ(bin->as<const std::uint8_t>()[2], 255);
  EXPECT_EQ(bin->as<const std::uint8_t>()[7], 255);
  EXPECT_EQ(bin->as<const std::uint8_t>()[0], 0);
}

}  // namespace
}  // namespace fluocast::segment
