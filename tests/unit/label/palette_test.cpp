#include <gtest/gtest.h>

#include "label/palette.hpp"

namespace fluocast::label {
namespace {

// A 4×4 checkerboard of 2×2-voxel tiles, 16 IDs; every tile touches up to 8 others.
LabelVolume tiles() {
  LabelVolume l({8, 8, 1}, {1, 1, 1});
  for (int y = 0; y < 8; ++y)
    for (int x = 0; x < 8; ++x) l.ids[l.index(x, y, 0)] = 100 + (y / 2) * 4 + (x / 2);
  return l;
}

TEST(Palette, BrightFluorescentColours) {
  for (Rgb8 c : fluorescent_palette()) {
    EXPECT_GE(std::max({c.r, c.g, c.b}), 200) << "every colour is bright";
  }
  EXPECT_EQ(hashed_color(5, 1), hashed_color(5, 1));
}

TEST(Palette, TouchingComponentsGetDifferentColours) {
  const LabelVolume l = tiles();
  auto adj = adjacent_ids(l);
  EXPECT_EQ(adj.size(), 42u);  // 24 edge-sharing + 18 corner-sharing pairs in a 4×4 grid
  for (std::uint32_t seed : {0u, 1u, 2u}) {
    auto table = assign_colors(l, seed);
    ASSERT_TRUE(table.ok());
    EXPECT_EQ(table->entries.size(), 16u);
    for (auto [a, b] : adj) EXPECT_NE(table->color_of(a), table->color_of(b)) << a << " vs " << b;
  }
  // Deterministic for a seed.
  const auto a = assign_colors(l, 3).value(), b = assign_colors(l, 3).value();
  for (std::size_t i = 0; i < a.entries.size(); ++i) EXPECT_EQ(a.entries[i].rgb, b.entries[i].rgb);
}

TEST(Palette, ColorizeModulatesByIntensity) {
  LabelVolume l({3, 1, 1}, {1, 1, 1});
  l.ids = {0, 7, 7};
  core::Volume v({3, 1, 1}, core::DataType::kU8);
  v.as<std::uint8_t>()[1] = 255;
  v.as<std::uint8_t>()[2] = 51;  // 0.2
  ColorTable t;
  t.entries = {{7, Rgb8{200, 100, 50}}};
  auto rgb = colorize(l, t, &v);
  ASSERT_TRUE(rgb.ok());
  EXPECT_EQ(*rgb, (std::vector<std::uint8_t>{0, 0, 0, 200, 100, 50, 40, 20, 10}));
  auto flat = colorize(l, t, nullptr);
  EXPECT_EQ((*flat)[6], 200);
  core::Volume wrong({2, 1, 1}, core::DataType::kU8);
  EXPECT_FALSE(colorize(l, t, &wrong).ok());
  auto dense = dense_color_lookup(t);
  ASSERT_TRUE(dense.ok());
  ASSERT_EQ(dense->size(), 8u);
  EXPECT_EQ((*dense)[7], Rgb8(200, 100, 50));
  EXPECT_EQ((*dense)[0], Rgb8(0));
  EXPECT_EQ(dense_color_lookup(t, 7).error().code, core::ErrorCode::kResourceExhausted);
  EXPECT_EQ(t.color_of(0), Rgb8(0));
  EXPECT_EQ(t.color_of(8), Rgb8(0));
}

}  // namespace
}  // namespace fluocast::label
