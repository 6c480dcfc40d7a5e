#include "stream/jpeg_encoder.hpp"

#include <gtest/gtest.h>

#include "jpeg_test_util.hpp"

namespace fluocast::stream {
namespace {

TEST(JpegEncoder, RoundTripsAGradientAtHighQuality) {
  auto encoder = JpegEncoder::create();
  ASSERT_TRUE(encoder.ok());
  const int w = 96, h = 64;
  auto px = test::gradient_rgba(w, h);
  auto frame = encoder->encode(ImageView{w, h, false, px}, EncodeParams{95, Subsampling::k444});
  ASSERT_TRUE(frame.ok()) << frame.error().message;
  ASSERT_TRUE(frame->jpeg);
  EXPECT_EQ(frame->width, w);
  EXPECT_EQ(frame->height, h);
  EXPECT_EQ(frame->quality, 95);
  EXPECT_GE(frame->encode_ms, 0.0);
  test::Decoded d;
  ASSERT_TRUE(test::decode_jpeg(*frame->jpeg, d));
  EXPECT_EQ(d.width, w);
  EXPECT_EQ(d.height, h);
  EXPECT_EQ(d.subsampling, TJSAMP_444);
  EXPECT_GT(test::psnr_rgb(px, d.rgba), 38.0);
}

TEST(JpegEncoder, SubsamplingAndQualityChangeTheOutput) {
  auto encoder = JpegEncoder::create();
  ASSERT_TRUE(encoder.ok());
  const int w = 128, h = 128;
  auto px = test::gradient_rgba(w, h);
  auto hi = encoder->encode(ImageView{w, h, false, px}, EncodeParams{95, Subsampling::k444});
  auto lo = encoder->encode(ImageView{w, h, false, px}, EncodeParams{40, Subsampling::k420});
  ASSERT_TRUE(hi.ok());
  ASSERT_TRUE(lo.ok());
  EXPECT_LT(lo->jpeg->size(), hi->jpeg->size());
  test::Decoded d;
  ASSERT_TRUE(test::decode_jpeg(*lo->jpeg, d));
  EXPECT_EQ(d.subsampling, TJSAMP_420);
}

TEST(JpegEncoder, BottomUpImagesAreFlipped) {
  auto encoder = JpegEncoder::create();
  ASSERT_TRUE(encoder.ok());
  const int w = 16, h = 16;
  // First stored row red, everything else blue. Bottom-up: the first stored row is the image's last.
  std::vector<std::uint8_t> px(w * h * 4, 0);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      auto* p = &px[(y * w + x) * 4];
      p[0] = y < 4 ? 255 : 0;
      p[2] = y < 4 ? 0 : 255;
      p[3] = 255;
    }
  auto frame = encoder->encode(ImageView{w, h, true, px}, EncodeParams{95, Subsampling::k444});
  ASSERT_TRUE(frame.ok());
  test::Decoded d;
  ASSERT_TRUE(test::decode_jpeg(*frame->jpeg, d));
  const auto* top = &d.rgba[(1 * w + 8) * 4];
  const auto* bottom = &d.rgba[((h - 2) * w + 8) * 4];
  EXPECT_LT(top[0], 60);
  EXPECT_GT(top[2], 200);
  EXPECT_GT(bottom[0], 200);
  EXPECT_LT(bottom[2], 60);
}

TEST(JpegEncoder, RejectsBadInput) {
  auto encoder = JpegEncoder::create();
  ASSERT_TRUE(encoder.ok());
  std::vector<std::uint8_t> px(10, 0);
  auto small = encoder->encode(ImageView{8, 8, false, px}, EncodeParams{});
  ASSERT_FALSE(small.ok());
  EXPECT_EQ(small.error().code, core::ErrorCode::kInvalidArgument);
  auto empty = encoder->encode(ImageView{0, 8, false, px}, EncodeParams{});
  EXPECT_FALSE(empty.ok());
  auto px2 = test::gradient_rgba(8, 8);
  EXPECT_FALSE(encoder->encode(ImageView{8, 8, false, px2}, EncodeParams{0, Subsampling::k420}).ok());
  EXPECT_FALSE(encoder->encode(ImageView{8, 8, false, px2}, EncodeParams{101, Subsampling::k420}).ok());
  // The encoder still works after errors.
  EXPECT_TRUE(encoder->encode(ImageView{8, 8, false, px2}, EncodeParams{}).ok());
}

}  // namespace
}  // namespace fluocast::stream
