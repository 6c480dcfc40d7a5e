#include "stream/frame_deduplicator.hpp"

#include <gtest/gtest.h>

namespace fluocast::stream {
namespace {

TEST(FrameDeduplicator, SuppressesIdenticalBytesOnly) {
  FrameDeduplicator dedup;
  auto a = std::make_shared<const std::string>("jpeg-bytes-A");
  auto a_copy = std::make_shared<const std::string>("jpeg-bytes-A");
  auto b = std::make_shared<const std::string>("jpeg-bytes-B");
  EXPECT_FALSE(dedup.is_duplicate(a));
  EXPECT_TRUE(dedup.is_duplicate(a_copy));
  EXPECT_FALSE(dedup.is_duplicate(b));
  EXPECT_FALSE(dedup.is_duplicate(a));
  dedup.reset();
  EXPECT_FALSE(dedup.is_duplicate(a));
  EXPECT_FALSE(dedup.is_duplicate(nullptr));
}

TEST(FrameDeduplicator, HashDependsOnEveryByte) {
  std::string x(1000, 'x');
  std::string y = x;
  y[999] = 'y';
  std::string z = x;
  z[3] = 'z';
  EXPECT_NE(FrameDeduplicator::hash_bytes(x), FrameDeduplicator::hash_bytes(y));
  EXPECT_NE(FrameDeduplicator::hash_bytes(x), FrameDeduplicator::hash_bytes(z));
  EXPECT_EQ(FrameDeduplicator::hash_bytes(x), FrameDeduplicator::hash_bytes(std::string(1000, 'x')));
}

}  // namespace
}  // namespace fluocast::stream
