// Channel calculations, extract and delete on streamed channels (issue #9): the result written
// slab by slab as a raw NRRD and read back equals the in-memory result voxel for voxel, for every
// operation and data type, with at most one slab of each operand and of the result held at once;
// cancellation, a full disk, a failing read and bad operands leave no file and a clear error.
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <limits>
#include <memory>
#include <string>

#include <gtest/gtest.h>

#include "io/open_dataset.hpp"
#include "segment/channel_calc.hpp"
#include "segment/mask_stats.hpp"
#include "segment/sparse_mask.hpp"

namespace fluocast::segment {
namespace {

namespace fs = std::filesystem;

constexpr glm::ivec3 kDims{37, 29, 23};  // odd sizes: slabs end short of the last plane

// Reads boxes of a dense volume (a streamed channel whose file is memory), counting the largest box.
class DenseSource final : public core::VoxelSource {
 public:
  explicit DenseSource(std::shared_ptr<const core::Volume> volume, bool fail = false)
      : volume_(std::move(volume)), fail_(fail) {}
  core::Status read_box(glm::ivec3 origin, glm::ivec3 size, std::span<std::byte> out) const override {
    if (fail_ && origin.z > 0) return core::make_error(core::ErrorCode::kCorruptData, "chunk 3 is truncated");
    largest_box = std::max(largest_box, out.size());
    return volume_->read_box(origin, size, out);
  }
  mutable std::size_t largest_box = 0;

 private:
  std::shared_ptr<const core::Volume> volume_;
  bool fail_;
};

core::Volume make_dense(core::DataType type, int seed) {
  core::Volume v(kDims, type, {0.4, 0.4, 1.5});
  for (int z = 0; z < kDims.z; ++z)
    for (int y = 0; y < kDims.y; ++y)
      for (int x = 0; x < kDims.x; ++x) {
        const int value = (x * 7 + y * 13 + z * 29 + seed * 31) % 251;
        const std::size_t i = v.index(x, y, z);
        switch (type) {
          case core::DataType::kU8: v.as<std::uint8_t>()[i] = static_cast<std::uint8_t>(value); break;
          case core::DataType::kU16: v.as<std::uint16_t>()[i] = static_cast<std::uint16_t>(value * 16); break;  // 12-bit
          case core::DataType::kF32:
            v.as<float>()[i] = value == 17 ? std::numeric_limits<float>::quiet_NaN() : static_cast<float>(value) * 0.25f;
            break;
        }
      }
  v.compute_range();
  return v;
}

// The dense volume as a streamed channel (same dims, spacing, range and significant bits).
std::shared_ptr<const core::Volume> streamed_of(const std::shared_ptr<const core::Volume>& dense,
                                                std::shared_ptr<DenseSource>* source = nullptr, bool fail = false) {
  auto src = std::make_shared<DenseSource>(dense, fail);
  if (source != nullptr) *source = src;
  auto v = std::make_shared<core::Volume>(core::Volume::streamed(dense->dims(), dense->type(), dense->spacing_um(), src));
  v->set_range(dense->min_value(), dense->max_value());
  v->set_significant_bits(dense->significant_bits());
  return v;
}

// The NRRD at `path`, opened streamed as fluocast opens a derived channel, read whole.
core::Volume read_back(const fs::path& path) {
  io::OpenOptions options;
  options.stream_above_bytes = 1;
  auto dataset = io::open_dataset(path.string(), options);
  EXPECT_TRUE(dataset.ok()) << dataset.error().message;
  auto tp = (*dataset)->timepoint(0);
  EXPECT_TRUE(tp.ok());
  const core::Volume& streamed = *(*tp)->channels.front();
  EXPECT_TRUE(streamed.is_streamed());
  core::Volume whole(streamed.dims(), streamed.type(), streamed.spacing_um());
  EXPECT_TRUE(streamed.read_box({0, 0, 0}, streamed.dims(), whole.bytes()).ok());
  whole.compute_range();
  EXPECT_EQ(streamed.min_value(), whole.min_value()) << "the open pass's range";
  EXPECT_EQ(streamed.max_value(), whole.max_value());
  return whole;
}

void expect_same_voxels(const core::Volume& streamed, const core::Volume& memory) {
  ASSERT_EQ(streamed.dims(), memory.dims());
  ASSERT_EQ(streamed.type(), memory.type());
  EXPECT_EQ(streamed.spacing_um(), memory.spacing_um());
  ASSERT_EQ(streamed.byte_size(), memory.byte_size());
  EXPECT_EQ(std::memcmp(streamed.bytes().data(), memory.bytes().data(), memory.byte_size()), 0);
  EXPECT_EQ(streamed.min_value(), memory.min_value());
  EXPECT_EQ(streamed.max_value(), memory.max_value());
}

bool folder_empty(const fs::path& dir) { return fs::is_empty(dir); }

// A folder of its own that removes itself.
class TempDir {
 public:
  explicit TempDir(const std::string& name)
      : path_(fs::temp_directory_path() / ("fluocast-" + name + "-" + std::to_string(::getpid()))) {
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  const fs::path& path() const { return path_; }

 private:
  fs::path path_;
};

TEST(StreamedChannelCalc, EveryOperationEqualsTheInMemoryResultWithOneSlabHeld) {
  TempDir dir("streamed-calc");
  for (const auto& [ta, tb] : {std::pair{core::DataType::kU16, core::DataType::kU8},
                              std::pair{core::DataType::kU8, core::DataType::kU8},
                              std::pair{core::DataType::kF32, core::DataType::kU16}}) {
    auto a = std::make_shared<const core::Volume>(make_dense(ta, 1));
    auto b = std::make_shared<const core::Volume>(make_dense(tb, 2));
    for (const ChannelOp op :
         {ChannelOp::kAdd, ChannelOp::kSubtract, ChannelOp::kDivide, ChannelOp::kMin, ChannelOp::kInvert}) {
      SCOPED_TRACE(std::string(core::data_type_name(ta)) + " " + core::data_type_name(tb) + " " + channel_op_name(op));
      std::shared_ptr<DenseSource> source_a;
      std::shared_ptr<DenseSource> source_b;
      auto sa = streamed_of(a, &source_a);
      auto sb = streamed_of(b, &source_b);
      const bool unary = op == ChannelOp::kInvert;
      auto memory = calculate(op, *a, unary ? nullptr : b.get());
      ASSERT_TRUE(memory.ok());
      StreamedCalcOptions options;
      options.slab_bytes = static_cast<std::size_t>(kDims.x) * kDims.y * 12;  // 3 f32 planes, 6 u16, 12 u8
      double last = 0.0;
      int reports = 0;
      options.report = [&](double fraction) -> core::Status {
        EXPECT_GT(fraction, last);
        last = fraction;
        ++reports;
        return {};
      };
      const fs::path target = dir.path() / "calc.nrrd";
      auto written = write_calculation(target, op, *sa, unary ? nullptr : sb.get(), options);
      ASSERT_TRUE(written.ok()) << written.error().message;
      EXPECT_EQ(written->type, memory->type());
      // Slabs of as many planes as fit the bound in the widest of the buffers' types.
      const std::size_t plane = static_cast<std::size_t>(kDims.x) * kDims.y;
      std::size_t widest = std::max(core::bytes_per_voxel(ta), core::bytes_per_voxel(memory->type()));
      if (!unary) widest = std::max(widest, core::bytes_per_voxel(tb));
      const int planes = static_cast<int>(12 / widest);
      EXPECT_EQ(written->slabs, (kDims.z + planes - 1) / planes);
      EXPECT_EQ(reports, written->slabs);
      EXPECT_EQ(last, 1.0);
      // Bounded: that many planes of each operand and of the result, never the channel.
      const std::size_t bound = planes * plane *
                                (core::bytes_per_voxel(ta) + (unary ? 0 : core::bytes_per_voxel(tb)) +
                                 core::bytes_per_voxel(memory->type()));
      EXPECT_EQ(written->peak_buffer_bytes, bound);
      EXPECT_LE(written->peak_buffer_bytes, 3 * options.slab_bytes);
      EXPECT_EQ(source_a->largest_box, planes * plane * core::bytes_per_voxel(ta));
      expect_same_voxels(read_back(target), *memory);
    }
  }
}

TEST(StreamedChannelCalc, ExtractAndDeleteEqualTheInMemoryResultForDenseAndSparseMasks) {
  TempDir dir("streamed-extract");
  auto channel = std::make_shared<const core::Volume>(make_dense(core::DataType::kU16, 3));
  // A ball in the lower planes: the upper slabs of the sparse mask hold nothing.
  auto dense_mask = std::make_shared<core::Volume>(kDims, core::DataType::kU8, channel->spacing_um());
  for (int z = 0; z < kDims.z; ++z)
    for (int y = 0; y < kDims.y; ++y)
      for (int x = 0; x < kDims.x; ++x) {
        const int dx = x - 18, dy = y - 14, dz = z - 5;
        const bool in = dx * dx + dy * dy + dz * dz < 64;
        dense_mask->as<std::uint8_t>()[dense_mask->index(x, y, z)] = in ? 255 : (x % 5 == 0 ? 100 : 0);
      }
  auto sparse = std::make_shared<SparseMask>(kDims, channel->spacing_um())
                    ->with_region(*dense_mask, nullptr, {0, 0, 0}, {0, 0, 0}, kDims, false);
  ASSERT_TRUE(sparse.ok());
  auto sparse_volume = sparse_mask_volume(*sparse);
  auto streamed_channel = streamed_of(channel);
  for (const bool extract : {true, false}) {
    auto memory = extract ? extract_selection(*channel, *dense_mask) : delete_selection(*channel, *dense_mask);
    ASSERT_TRUE(memory.ok());
    for (const auto& mask : {streamed_of(dense_mask), sparse_volume}) {
      SCOPED_TRACE(std::string(extract ? "extract" : "delete") + (mask == sparse_volume ? " sparse" : " dense"));
      StreamedCalcOptions options;
      options.slab_bytes = static_cast<std::size_t>(kDims.x) * kDims.y * 2 * 4;  // 4 planes
      const fs::path target = dir.path() / "masked.nrrd";
      auto written = extract ? write_extract_selection(target, *streamed_channel, *mask, options)
                             : write_delete_selection(target, *streamed_channel, *mask, options);
      ASSERT_TRUE(written.ok()) << written.error().message;
      EXPECT_EQ(written->peak_buffer_bytes, static_cast<std::size_t>(kDims.x) * kDims.y * 4 * 3);
      core::Volume back = read_back(target);
      ASSERT_EQ(std::memcmp(back.bytes().data(), memory->bytes().data(), memory->byte_size()), 0);
      EXPECT_EQ(back.max_value(), memory->max_value());
    }
  }
}

TEST(StreamedChannelCalc, CancelFullDiskReadErrorsAndBadOperandsLeaveNoFile) {
  TempDir dir("streamed-calc-errors");
  auto a = std::make_shared<const core::Volume>(make_dense(core::DataType::kU8, 4));
  auto sa = streamed_of(a);
  const fs::path target = dir.path() / "out.nrrd";
  StreamedCalcOptions options;
  options.slab_bytes = static_cast<std::size_t>(kDims.x) * kDims.y;  // one plane
  int slabs = 0;
  options.report = [&](double) -> core::Status {
    return ++slabs == 3 ? core::Status(core::make_error(core::ErrorCode::kCancelled, "cancelled")) : core::Status{};
  };
  auto cancelled = write_calculation(target, ChannelOp::kInvert, *sa, nullptr, options);
  ASSERT_FALSE(cancelled.ok());
  EXPECT_EQ(cancelled.error().code, core::ErrorCode::kCancelled);
  EXPECT_EQ(slabs, 3);
  EXPECT_TRUE(folder_empty(dir.path())) << "a cancelled job leaves no file, not even a temporary one";

  options.report = {};
  options.disk_reserve_bytes = std::uint64_t{1} << 62;  // no disk has that much room
  auto full = write_calculation(target, ChannelOp::kInvert, *sa, nullptr, options);
  ASSERT_FALSE(full.ok());
  EXPECT_EQ(full.error().code, core::ErrorCode::kResourceExhausted);
  EXPECT_NE(full.error().message.find("not enough free disk space for the new channel"), std::string::npos)
      << full.error().message;
  EXPECT_EQ(full.error().message.find(dir.path().string()), std::string::npos) << "no path in the message";
  EXPECT_TRUE(folder_empty(dir.path()));

  options.disk_reserve_bytes = 0;
  auto broken = write_calculation(target, ChannelOp::kInvert, *streamed_of(a, nullptr, /*fail=*/true), nullptr, options);
  ASSERT_FALSE(broken.ok());
  EXPECT_EQ(broken.error().code, core::ErrorCode::kCorruptData);
  EXPECT_TRUE(folder_empty(dir.path()));

  core::Volume other({kDims.x, kDims.y, kDims.z - 1}, core::DataType::kU8);
  auto mismatched = write_calculation(target, ChannelOp::kAdd, *sa, &other, options);
  ASSERT_FALSE(mismatched.ok());
  EXPECT_EQ(mismatched.error().code, core::ErrorCode::kInvalidArgument);
  auto no_b = write_calculation(target, ChannelOp::kMin, *sa, nullptr, options);
  ASSERT_FALSE(no_b.ok());
  EXPECT_EQ(no_b.error().code, core::ErrorCode::kInvalidArgument);
  auto wide_mask = write_extract_selection(target, *sa, other, options);
  ASSERT_FALSE(wide_mask.ok());
  EXPECT_EQ(wide_mask.error().code, core::ErrorCode::kInvalidArgument);
  EXPECT_TRUE(folder_empty(dir.path()));
}

}  // namespace
}  // namespace fluocast::segment
