#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "core/volume.hpp"

namespace fluocast::core {
namespace {

TEST(Volume, TwelveBitDataGetsScaleFromTrueMaximum) {
  Volume v({4, 3, 2}, DataType::kU16, {0.4, 0.4, 1.2});
  auto data = v.as<std::uint16_t>();
  for (std::size_t i = 0; i < data.size(); ++i) data[i] = static_cast<std::uint16_t>(i * 100);
  data[7] = 4095;
  v.compute_range();
  EXPECT_EQ(v.significant_bits(), 12);
  EXPECT_DOUBLE_EQ(v.max_value(), 4095.0);
  EXPECT_NEAR(v.intensity_scale(), 65535.0 / 4095.0, 1e-12);
  EXPECT_EQ(v.byte_size(), 4u * 3 * 2 * 2);
  EXPECT_DOUBLE_EQ(v.raw(3, 1, 0), 4095.0);
}

TEST(Volume, EightBitScaleIsOneAndFloatIgnoresNonFinite) {
  Volume u8({2, 2, 1}, DataType::kU8);
  u8.as<std::uint8_t>()[0] = 10;
  u8.compute_range();
  EXPECT_DOUBLE_EQ(u8.intensity_scale(), 1.0);

  Volume f({3, 1, 1}, DataType::kF32);
  auto fd = f.as<float>();
  fd[0] = std::numeric_limits<float>::quiet_NaN();
  fd[1] = std::numeric_limits<float>::infinity();
  fd[2] = 2.0f;
  f.compute_range();
  EXPECT_DOUBLE_EQ(f.max_value(), 2.0);
  EXPECT_DOUBLE_EQ(f.min_value(), 2.0);
  EXPECT_DOUBLE_EQ(f.intensity_scale(), 0.5);
}

TEST(Volume, ConstantZeroVolumeHasSafeScale) {
  Volume v({2, 2, 2}, DataType::kU16);
  v.compute_range();
  EXPECT_TRUE(std::isfinite(v.intensity_scale()));
  EXPECT_GT(v.intensity_scale(), 0.0);
}

TEST(CheckedVolumeBytes, RejectsNonPositiveAndOversizedBeforeAllocating) {
  auto ok = checked_volume_bytes({10, 20, 30}, 2, DataType::kU16, 1 << 20);
  ASSERT_TRUE(ok);
  EXPECT_EQ(*ok, 10u * 20 * 30 * 2 * 2);

  auto negative = checked_volume_bytes({10, -1, 30}, 1, DataType::kU8, 1 << 20);
  ASSERT_FALSE(negative);
  EXPECT_EQ(negative.error().code, ErrorCode::kCorruptData);

  // 2^62 voxels would overflow a naive product; must be refused, not wrapped.
  auto huge = checked_volume_bytes({1LL << 31, 1LL << 31, 1LL << 31}, 1, DataType::kF32, std::size_t(1) << 40);
  ASSERT_FALSE(huge);
  EXPECT_EQ(huge.error().code, ErrorCode::kResourceExhausted);
  EXPECT_NE(huge.error().message.find("exceeds"), std::string::npos);
}

}  // namespace
}  // namespace fluocast::core
