// The brick loader (render/brick_loader.hpp): reads boxes of streamed volumes on its threads,
// nearest first from a bounded queue; cancelled and orphaned requests are dropped unread; a
// failed read is a result with its error.
#include "render/brick_loader.hpp"

#include <atomic>
#include <chrono>
#include <cstring>
#include <future>
#include <thread>

#include <gtest/gtest.h>

namespace fluocast::render {
namespace {

// u16 voxels valued x + 10 y + 100 z; reads block while `gate` is closed, fail where x0 == 13.
class GatedSource final : public core::VoxelSource {
 public:
  core::Status read_box(glm::ivec3 origin, glm::ivec3 size, std::span<std::byte> out) const override {
    while (!open.load()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    ++reads;
    if (origin.x == 13) return core::make_error(core::ErrorCode::kIo, "chunk 13 is damaged");
    auto* v = reinterpret_cast<std::uint16_t*>(out.data());
    std::size_t i = 0;
    for (int z = 0; z < size.z; ++z)
      for (int y = 0; y < size.y; ++y)
        for (int x = 0; x < size.x; ++x) v[i++] = static_cast<std::uint16_t>(origin.x + x + 10 * (origin.y + y) + 100 * (origin.z + z));
    return {};
  }
  mutable std::atomic<bool> open{true};
  mutable std::atomic<int> reads{0};
};

std::shared_ptr<const core::Volume> streamed(const std::shared_ptr<GatedSource>& source) {
  auto volume = core::Volume::streamed({32, 32, 8}, core::DataType::kU16, {1, 1, 1}, source);
  return std::make_shared<const core::Volume>(std::move(volume));
}

BrickLoadRequest request(std::uint64_t ticket, const std::shared_ptr<const core::Volume>& v, int x0) {
  BrickLoadRequest r;
  r.ticket = ticket;
  r.volume = v;
  r.origin = {x0, 0, 0};
  r.size = {4, 2, 2};
  r.bytes = 4 * 2 * 2 * 2;
  return r;
}

std::vector<BrickLoadResult> wait_for(BrickLoader& loader, std::size_t count) {
  std::vector<BrickLoadResult> out;
  while (out.size() < count) loader.wait(out);
  return out;
}

TEST(BrickLoader, ReadsBoxesOffTheCallingThreadWithTheirValueRange) {
  auto source = std::make_shared<GatedSource>();
  auto volume = streamed(source);
  BrickLoader loader(2, 8);
  ASSERT_TRUE(loader.submit(request(1, volume, 4)));
  ASSERT_TRUE(loader.submit(request(2, volume, 13)));
  auto results = wait_for(loader, 2);
  for (const auto& r : results) {
    if (r.ticket == 1) {
      ASSERT_TRUE(r.status.ok());
      ASSERT_TRUE(r.data);
      ASSERT_EQ(r.data->size(), 32u);
      std::uint16_t first = 0, last = 0;
      std::memcpy(&first, r.data->data(), 2);
      std::memcpy(&last, r.data->data() + 30, 2);
      EXPECT_EQ(first, 4);
      EXPECT_EQ(last, 7 + 10 + 100);
      EXPECT_FLOAT_EQ(r.range[0], 4.0f / 65535.0f);
      EXPECT_FLOAT_EQ(r.range[1], 117.0f / 65535.0f);
    } else {
      EXPECT_FALSE(r.status.ok());
      EXPECT_NE(r.status.error().message.find("chunk 13"), std::string::npos);
      EXPECT_FALSE(r.data);
    }
  }
  std::vector<BrickLoadResult> none;
  loader.wait(none);  // nothing queued or running: returns at once
  EXPECT_TRUE(none.empty());
}

TEST(BrickLoader, TheQueueIsBoundedCancellableAndUrgentRequestsGoFirst) {
  auto source = std::make_shared<GatedSource>();
  auto volume = streamed(source);
  source->open = false;  // the worker blocks in its first read
  BrickLoader loader(1, 3);
  ASSERT_TRUE(loader.submit(request(1, volume, 0)));
  while (loader.queued() != 0) std::this_thread::sleep_for(std::chrono::milliseconds(1));  // taken by the worker
  EXPECT_TRUE(loader.submit(request(2, volume, 4)));
  EXPECT_TRUE(loader.submit(request(3, volume, 8)));
  EXPECT_TRUE(loader.submit(request(4, volume, 12)));
  EXPECT_FALSE(loader.submit(request(5, volume, 16))) << "bounded: a hint past the bound is refused";
  std::vector<BrickLoadRequest> displaced;
  EXPECT_TRUE(loader.submit(request(6, volume, 20), /*urgent=*/true, &displaced));
  ASSERT_EQ(displaced.size(), 1u);
  EXPECT_EQ(displaced[0].ticket, 4u) << "the farthest request makes room";
  std::vector<BrickLoadRequest> cancelled;
  loader.cancel_queued(cancelled);
  ASSERT_EQ(cancelled.size(), 3u);
  EXPECT_EQ(cancelled[0].ticket, 6u) << "urgent first";
  EXPECT_EQ(loader.queued(), 0u);
  source->open = true;
  auto results = wait_for(loader, 1);
  EXPECT_EQ(results[0].ticket, 1u);
  EXPECT_EQ(source->reads.load(), 1) << "cancelled requests are never read";
}

TEST(BrickLoader, ARequestWhoseVolumeIsGoneIsDroppedUnread) {
  auto source = std::make_shared<GatedSource>();
  auto volume = streamed(source);
  source->open = false;
  BrickLoader loader(1, 4);
  ASSERT_TRUE(loader.submit(request(1, volume, 0)));
  while (loader.queued() != 0) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  auto orphan = streamed(source);
  ASSERT_TRUE(loader.submit(request(2, orphan, 4)));
  orphan.reset();  // the dataset closed while its request waited
  source->open = true;
  auto results = wait_for(loader, 2);
  ASSERT_EQ(results.size(), 2u);
  EXPECT_FALSE(results[0].dropped);
  EXPECT_TRUE(results[1].dropped);
  EXPECT_FALSE(results[1].data);
  EXPECT_EQ(source->reads.load(), 1);
}

}  // namespace
}  // namespace fluocast::render
