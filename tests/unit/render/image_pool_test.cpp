#include "render/image_pool.hpp"

#include <gtest/gtest.h>

namespace fluocast::render {
namespace {

TEST(ImagePool, RecyclesReleasedImagesWithoutNewAllocations) {
  auto pool = ImagePool::create(2);
  const std::uint8_t* first_pixels = nullptr;
  {
    auto image = pool->acquire(64, 32);
    EXPECT_EQ(image->rgba.size(), 64u * 32u * 4u);
    first_pixels = image->rgba.data();
  }
  EXPECT_EQ(pool->free_count(), 1u);
  for (int i = 0; i < 10; ++i) {
    auto image = pool->acquire(32, 32);  // smaller: the old capacity is reused
    EXPECT_EQ(image->rgba.data(), first_pixels);
    EXPECT_EQ(image->width, 32);
  }
  EXPECT_EQ(pool->created_count(), 1u);
}

TEST(ImagePool, KeepsAtMostMaxFreeImages) {
  auto pool = ImagePool::create(2);
  {
    auto a = pool->acquire(4, 4);
    auto b = pool->acquire(4, 4);
    auto c = pool->acquire(4, 4);
  }
  EXPECT_EQ(pool->free_count(), 2u);
  EXPECT_EQ(pool->created_count(), 3u);
}

TEST(ImagePool, ImagesMayOutliveThePool) {
  auto pool = ImagePool::create(2);
  auto image = pool->acquire(4, 4);
  pool.reset();
  image->rgba[0] = 1;  // still valid; freed normally when released
  image.reset();
}

}  // namespace
}  // namespace fluocast::render
