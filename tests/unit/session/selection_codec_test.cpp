// Brush / ChannelCalculation / SelectionState translation (session/selection_codec): defaults for
// absent settings, camera and viewport fallbacks, clip planes from the scene, and every bad value
// refused before the engine sees it. Plus MaskStore round trips.
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>

#include <gtest/gtest.h>
#include <unistd.h>

#include "render/default_scene.hpp"
#include "core/level_chain.hpp"
#include "io/open_dataset.hpp"
#include "io/raw_nrrd_writer.hpp"
#include "segment/channel_calc.hpp"
#include "segment/sparse_mask.hpp"
#include "session/derived_channel.hpp"
#include "session/mask_store.hpp"
#include "session/scene_codec.hpp"
#include "session/selection_codec.hpp"

namespace fluocast::session {
namespace {

namespace v1 = fluocast::v1;

core::Scene test_scene() {
  core::DatasetInfo info;
  info.dims = {32, 24, 8};
  info.channel_count = 1;
  info.timepoint_count = 1;
  info.voxel_size_um = {0.5, 0.5, 2.0};
  info.channels.resize(1);
  return render::make_default_scene(info, 1.0);
}

v1::Brush good_brush() {
  v1::Brush b;
  b.set_type(v1::BRUSH_TYPE_APPEND);
  b.set_stroke_id(9);
  auto* p = b.add_points();
  p->set_x(0.25f);
  p->set_y(0.75f);
  p->set_pressure(0.8f);
  return b;
}

struct Fixture {
  core::Scene scene = test_scene();
  StrokeContext context{&scene, {32, 24, 8}, {0.5, 0.5, 2.0}, 320, 240};
};

TEST(StrokeFromProto, AbsentSettingsTakeTheDefaultsAndTheSessionsViewport) {
  Fixture f;
  auto r = stroke_from_proto(good_brush(), f.context);
  ASSERT_TRUE(r.ok()) << r.error().message;
  const segment::BrushSettings defaults;
  EXPECT_EQ(r->type, segment::BrushType::kAppend);
  EXPECT_EQ(r->brush.inner_radius_px, defaults.inner_radius_px);
  EXPECT_EQ(r->brush.outer_radius_px, defaults.outer_radius_px);
  EXPECT_EQ(r->brush.value_falloff, defaults.value_falloff);
  EXPECT_EQ(r->brush.iterations, defaults.iterations);
  EXPECT_EQ(r->viewport.width, 320);
  EXPECT_EQ(r->viewport.height, 240);
  ASSERT_EQ(r->points.size(), 1u);
  EXPECT_DOUBLE_EQ(r->points[0].position.x, 0.25);
  EXPECT_DOUBLE_EQ(r->points[0].position.y, 0.75);
  EXPECT_NEAR(r->points[0].pressure, 0.8, 1e-6);
  EXPECT_EQ(r->camera.distance, f.scene.view.camera.distance);
  EXPECT_TRUE(r->clip_planes.empty()) << "the full clip box cuts nothing";
}

TEST(StrokeFromProto, GivenSettingsCameraAndViewportWin) {
  Fixture f;
  v1::Brush b = good_brush();
  b.set_type(v1::BRUSH_TYPE_ERASE);
  b.mutable_settings()->set_inner_radius_px(4);
  b.mutable_settings()->set_outer_radius_px(12);
  b.mutable_settings()->set_seed_threshold(0.3f);
  b.mutable_settings()->set_value_falloff(0.0f);  // 0 differs from "absent"
  b.mutable_settings()->set_iterations(40);
  b.mutable_settings()->set_pressure_scales_size(false);
  camera_to_proto(f.scene.view.camera, 0, b.mutable_camera());
  b.mutable_camera()->set_distance(77.0);
  b.mutable_viewport()->set_width(64);
  b.mutable_viewport()->set_height(48);
  auto r = stroke_from_proto(b, f.context);
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r->type, segment::BrushType::kErase);
  EXPECT_FLOAT_EQ(static_cast<float>(r->brush.inner_radius_px), 4.0f);
  EXPECT_FLOAT_EQ(static_cast<float>(r->brush.seed_threshold), 0.3f);
  EXPECT_EQ(r->brush.value_falloff, 0.0);
  EXPECT_EQ(r->brush.iterations, 40);
  EXPECT_FALSE(r->brush.pressure_scales_size);
  EXPECT_EQ(r->camera.distance, 77.0);
  EXPECT_EQ(r->viewport.width, 64);
  EXPECT_EQ(r->viewport.height, 48);
}

TEST(StrokeFromProto, BadValuesAreRefused) {
  Fixture f;
  auto expect_invalid = [&](v1::Brush b, const char* what) {
    auto r = stroke_from_proto(b, f.context);
    ASSERT_FALSE(r.ok()) << what;
    EXPECT_EQ(r.error().code, core::ErrorCode::kInvalidArgument) << what;
  };
  v1::Brush b = good_brush();
  b.set_type(v1::BRUSH_TYPE_UNSPECIFIED);
  expect_invalid(b, "unspecified type");
  b = good_brush();
  b.clear_points();
  expect_invalid(b, "no points");
  b = good_brush();
  b.mutable_points(0)->set_x(std::numeric_limits<float>::quiet_NaN());
  expect_invalid(b, "NaN point");
  b = good_brush();
  b.mutable_points(0)->set_y(2.5f);
  expect_invalid(b, "point outside the view");
  b = good_brush();
  b.mutable_points(0)->set_pressure(-0.1f);
  expect_invalid(b, "negative pressure");
  b = good_brush();
  b.mutable_settings()->set_inner_radius_px(20);
  b.mutable_settings()->set_outer_radius_px(10);
  expect_invalid(b, "r2 < r1");
  b = good_brush();
  b.mutable_settings()->set_iterations(5000000);
  expect_invalid(b, "too many iterations");
  b = good_brush();
  b.mutable_settings()->set_seed_threshold(std::numeric_limits<float>::infinity());
  expect_invalid(b, "infinite threshold");
  b = good_brush();
  b.mutable_viewport()->set_width(0);
  b.mutable_viewport()->set_height(100);
  expect_invalid(b, "zero-width viewport");
  b = good_brush();
  camera_to_proto(f.scene.view.camera, 0, b.mutable_camera());
  b.mutable_camera()->set_distance(std::numeric_limits<double>::quiet_NaN());
  expect_invalid(b, "NaN camera");
  b = good_brush();
  for (int i = 0; i < 10001; ++i) *b.add_points() = b.points(0);
  expect_invalid(b, "too many points");
}

TEST(ClipPlanes, MatchTheRenderersClipBox) {
  core::ClipParams clip;
  clip.low = {0.25f, 0.0f, 0.0f};
  clip.high = {1.0f, 0.5f, 1.0f};
  const glm::ivec3 dims{32, 24, 8};
  const glm::dvec3 spacing{0.5, 0.5, 2.0};
  const auto planes = clip_planes(clip, dims, spacing);
  ASSERT_EQ(planes.size(), 2u);
  const glm::dvec3 extent = glm::dvec3(dims) * spacing;  // 16 x 12 x 16 µm, centred
  auto kept = [&](glm::dvec3 p) {
    for (const auto& plane : planes) {
      if (glm::dot(plane.normal, p) + plane.offset < 0.0) return false;
    }
    return true;
  };
  EXPECT_TRUE(kept({0.0, -1.0, 0.0}));
  EXPECT_FALSE(kept({-extent.x * 0.3, -1.0, 0.0})) << "left of x = 25%";
  EXPECT_FALSE(kept({0.0, 1.0, 0.0})) << "above y = 50%";
  // A rotated plane set always yields six planes.
  clip.rotation = glm::angleAxis(0.3f, glm::vec3(0, 0, 1));
  EXPECT_EQ(clip_planes(clip, dims, spacing).size(), 6u);
}

TEST(ChannelOpFromProto, MapsEveryOpAndRefusesUnspecified) {
  EXPECT_EQ(*channel_op_from_proto(v1::CHANNEL_OP_ADD), segment::ChannelOp::kAdd);
  EXPECT_EQ(*channel_op_from_proto(v1::CHANNEL_OP_SUBTRACT), segment::ChannelOp::kSubtract);
  EXPECT_EQ(*channel_op_from_proto(v1::CHANNEL_OP_DIVIDE), segment::ChannelOp::kDivide);
  EXPECT_EQ(*channel_op_from_proto(v1::CHANNEL_OP_MIN), segment::ChannelOp::kMin);
  EXPECT_EQ(*channel_op_from_proto(v1::CHANNEL_OP_INVERT), segment::ChannelOp::kInvert);
  EXPECT_FALSE(channel_op_from_proto(v1::CHANNEL_OP_UNSPECIFIED).ok());
}

TEST(SelectionStateToProto, CarriesStatisticsAndOmitsTheBoxWhenEmpty) {
  SelectionSummary s;
  s.channel_index = 2;
  s.stroke_id = 5;
  s.stats.selected_voxels = 10;
  s.stats.selected_volume_um3 = 5.0;
  s.stats.bbox_lo = {1, 2, 3};
  s.stats.bbox_hi = {4, 5, 6};
  s.undo_steps = 3;
  v1::SelectionState m;
  selection_state_to_proto(s, &m);
  EXPECT_EQ(m.channel_index(), 2u);
  EXPECT_EQ(m.stroke_id(), 5u);
  EXPECT_EQ(m.selected_voxels(), 10u);
  EXPECT_EQ(m.bbox_hi().z(), 6.0);
  EXPECT_EQ(m.undo_steps(), 3u);
  SelectionSummary empty;
  v1::SelectionState e;
  selection_state_to_proto(empty, &e);
  EXPECT_FALSE(e.has_bbox_lo());
}

TEST(MaskStore, SavesLoadsAndRemovesMasks) {
  const auto dir = std::filesystem::path(::testing::TempDir()) / ("masks-" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  auto store = MaskStore::open(dir);
  ASSERT_TRUE(store.ok());
  const std::string id = "0123456789abcdef0123456789abcdef";
  auto mask = std::make_shared<core::Volume>(glm::ivec3{8, 6, 4}, core::DataType::kU8, glm::dvec3{0.5, 0.5, 2.0});
  mask->as<std::uint8_t>()[mask->index(3, 2, 1)] = 255;
  mask->as<std::uint8_t>()[mask->index(4, 2, 1)] = 100;
  (*store)->save(id, 1, mask);
  (*store)->flush();
  auto loaded = (*store)->load(id, 1, {8, 6, 4});
  ASSERT_TRUE(loaded.ok()) << loaded.error().message;
  EXPECT_TRUE(std::equal(loaded->bytes().begin(), loaded->bytes().end(), mask->bytes().begin()));
  EXPECT_EQ((*store)->load(id, 0, {8, 6, 4}).error().code, core::ErrorCode::kNotFound);
  EXPECT_FALSE((*store)->load(id, 1, {8, 6, 5}).ok()) << "other dims are refused";
  EXPECT_FALSE((*store)->load("../escape", 1, {8, 6, 4}).ok());
  // An empty mask removes the file.
  (*store)->save(id, 1, std::make_shared<core::Volume>(glm::ivec3{8, 6, 4}, core::DataType::kU8));
  (*store)->flush();
  EXPECT_EQ((*store)->load(id, 1, {8, 6, 4}).error().code, core::ErrorCode::kNotFound);
  store->reset();
  std::filesystem::remove_all(dir);
}

// Issue #9 p5: the selection of a streamed channel (a sparse mask) is kept as its painted bricks
// (`.fsm`) and read back voxel for voxel by a new store (a restart); a save of the other form
// replaces it; a damaged file is refused clearly and left where it is.
TEST(MaskStore, KeepsSparseMasksOfStreamedChannelsAcrossARestart) {
  const auto dir = std::filesystem::path(::testing::TempDir()) / ("sparse-masks-" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  const std::string id = "0123456789abcdef0123456789abcdef";
  const glm::ivec3 dims{40, 36, 34};  // 2x2x2 sparse bricks, partial ones at the far ends
  core::Volume channel(dims, core::DataType::kU8, glm::dvec3{0.5, 0.5, 2.0});
  core::Volume dense(dims, core::DataType::kU8, glm::dvec3{0.5, 0.5, 2.0});
  for (int z = 30; z < 34; ++z)
    for (int y = 2; y < 36; ++y) {
      dense.as<std::uint8_t>()[dense.index(38, y, z)] = 255;
      channel.as<std::uint8_t>()[channel.index(38, y, z)] = static_cast<std::uint8_t>(y * 7);
    }
  dense.as<std::uint8_t>()[dense.index(1, 1, 1)] = 100;
  auto sparse = segment::sparse_from_dense(dense, channel);
  ASSERT_TRUE(sparse.ok()) << sparse.error().message;
  const auto expected_stats = (*sparse)->stats();
  const auto same_voxels = [&](const core::Volume& loaded) {
    core::Volume whole(dims, core::DataType::kU8);
    EXPECT_TRUE(loaded.read_box(glm::ivec3(0), dims, whole.bytes()).ok());
    return std::equal(whole.bytes().begin(), whole.bytes().end(), dense.bytes().begin());
  };
  {
    auto store = MaskStore::open(dir);
    ASSERT_TRUE(store.ok());
    (*store)->save(id, 2, segment::sparse_mask_volume(*sparse));
  }  // the store's end writes what is pending: a server stopping
  EXPECT_TRUE(std::filesystem::exists(dir / (id + ".c2.fsm")));
  EXPECT_FALSE(std::filesystem::exists(dir / (id + ".c2.tif")));
  auto store = MaskStore::open(dir);  // a restart
  ASSERT_TRUE(store.ok());
  auto loaded = (*store)->load(id, 2, dims);
  ASSERT_TRUE(loaded.ok()) << loaded.error().message;
  const segment::SparseMask* back = segment::sparse_mask_of(*loaded);
  ASSERT_NE(back, nullptr) << "a sparse mask comes back sparse";
  EXPECT_EQ(back->allocated_bricks(), (*sparse)->allocated_bricks());
  EXPECT_TRUE(same_voxels(*loaded)) << "voxel for voxel";
  EXPECT_EQ(back->stats().selected_voxels, expected_stats.selected_voxels);
  EXPECT_EQ(back->stats().mean_intensity, expected_stats.mean_intensity);
  EXPECT_FALSE((*store)->load(id, 2, {40, 36, 35}).ok()) << "other dims are refused";
  auto over = (*store)->load(id, 2, dims, segment::SparseMask::brick_bytes());
  ASSERT_FALSE(over.ok());
  EXPECT_EQ(over.error().code, core::ErrorCode::kResourceExhausted);

  // The channel is in memory after all: a dense save replaces the sparse file, and back again.
  (*store)->save(id, 2, std::make_shared<core::Volume>(dense));
  (*store)->flush();
  EXPECT_FALSE(std::filesystem::exists(dir / (id + ".c2.fsm")));
  auto as_dense = (*store)->load(id, 2, dims);
  ASSERT_TRUE(as_dense.ok());
  EXPECT_EQ(segment::sparse_mask_of(*as_dense), nullptr);
  EXPECT_TRUE(same_voxels(*as_dense));
  (*store)->save(id, 2, segment::sparse_mask_volume(*sparse));
  (*store)->flush();
  EXPECT_FALSE(std::filesystem::exists(dir / (id + ".c2.tif")));

  // A damaged file: a clear error, the file left for inspection (a later save replaces it).
  const auto path = dir / (id + ".c2.fsm");
  std::filesystem::resize_file(path, std::filesystem::file_size(path) - 5);
  const auto size = std::filesystem::file_size(path);
  auto damaged = (*store)->load(id, 2, dims);
  ASSERT_FALSE(damaged.ok());
  EXPECT_NE(damaged.error().message.find("damaged"), std::string::npos) << damaged.error().message;
  EXPECT_EQ(damaged.error().message.find(dir.string()), std::string::npos) << "no paths";
  EXPECT_EQ(std::filesystem::file_size(path), size);

  // An empty selection removes the file.
  (*store)->save(id, 2, segment::sparse_mask_volume((*sparse)->cleared()));
  (*store)->flush();
  EXPECT_EQ((*store)->load(id, 2, dims).error().code, core::ErrorCode::kNotFound);
  store->reset();
  std::filesystem::remove_all(dir);
}

// Derived channels (issue #6): any data type, all-zero kept, the name beside it, null removes
// both, other dims and a bad session id refused, and masks of the same index stay apart.
TEST(MaskStore, SavesLoadsAndRemovesDerivedChannels) {
  const auto dir = std::filesystem::path(::testing::TempDir()) / ("channels-" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  auto store = MaskStore::open(dir);
  ASSERT_TRUE(store.ok());
  const std::string id = "0123456789abcdef0123456789abcdef";
  auto channel = std::make_shared<core::Volume>(glm::ivec3{8, 6, 4}, core::DataType::kU16, glm::dvec3{0.5, 0.5, 2.0});
  channel->as<std::uint16_t>()[channel->index(3, 2, 1)] = 4000;
  channel->as<std::uint16_t>()[channel->index(7, 5, 3)] = 17;
  (*store)->save_channel(id, 3, channel, "min(0, 1)");
  auto zeros = std::make_shared<core::Volume>(glm::ivec3{8, 6, 4}, core::DataType::kF32);
  (*store)->save_channel(id, 4, zeros, "empty");
  auto mask = std::make_shared<core::Volume>(glm::ivec3{8, 6, 4}, core::DataType::kU8);
  mask->as<std::uint8_t>()[0] = 255;
  (*store)->save(id, 3, mask);
  (*store)->flush();
  auto loaded = (*store)->load_channel(id, 3, {8, 6, 4});
  ASSERT_TRUE(loaded.ok()) << loaded.error().message;
  EXPECT_EQ(loaded->name, "min(0, 1)");
  EXPECT_EQ(loaded->volume.type(), core::DataType::kU16);
  EXPECT_TRUE(std::equal(loaded->volume.bytes().begin(), loaded->volume.bytes().end(), channel->bytes().begin()));
  EXPECT_DOUBLE_EQ(loaded->volume.spacing_um().z, 2.0);
  auto empty = (*store)->load_channel(id, 4, {8, 6, 4});
  ASSERT_TRUE(empty.ok()) << "an all-zero channel is still a channel: " << empty.error().message;
  EXPECT_EQ(empty->volume.type(), core::DataType::kF32);
  EXPECT_EQ(empty->name, "empty");
  auto m = (*store)->load(id, 3, {8, 6, 4});
  ASSERT_TRUE(m.ok());
  EXPECT_EQ(m->as<std::uint8_t>()[0], 255);
  EXPECT_FALSE((*store)->load_channel(id, 3, {8, 6, 5}).ok()) << "other dims are refused";
  EXPECT_FALSE((*store)->load_channel("../escape", 3, {8, 6, 4}).ok());
  EXPECT_EQ((*store)->load_channel(id, 5, {8, 6, 4}).error().code, core::ErrorCode::kNotFound);
  (*store)->save_channel(id, 3, nullptr, {});
  (*store)->flush();
  EXPECT_EQ((*store)->load_channel(id, 3, {8, 6, 4}).error().code, core::ErrorCode::kNotFound);
  EXPECT_FALSE(std::filesystem::exists(dir / (id + ".d3.name")));
  EXPECT_TRUE((*store)->load(id, 3, {8, 6, 4}).ok()) << "the mask of the same index stays";
  store->reset();
  std::filesystem::remove_all(dir);
}

// Derived channels of streamed channels (issue #9): the calculation's raw NRRD becomes the
// stored copy, leftovers of a crash go at open, the stored file opens streamed with the levels
// the dataset's channels have (equal to the in-memory result's box averages), and bad files or
// other dims are clear errors naming no path.
TEST(MaskStore, KeepsStreamedDerivedChannelsAndOpensThemStreamedWithTheDatasetsLevels) {
  namespace fs = std::filesystem;
  const auto dir = fs::path(::testing::TempDir()) / ("streamed-channels-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string id = "0123456789abcdef0123456789abcdef";
  std::ofstream(dir / (id + ".calc99.nrrd")) << "a calculation cut short";
  std::ofstream(dir / ("." + id + ".calc98.nrrd.tmp-1-0")) << "its temporary file";
  auto store = MaskStore::open(dir);
  ASSERT_TRUE(store.ok());
  EXPECT_FALSE(fs::exists(dir / (id + ".calc99.nrrd"))) << "leftovers of a crash are removed at open";
  EXPECT_FALSE(fs::exists(dir / ("." + id + ".calc98.nrrd.tmp-1-0")));

  // The dataset: one u16 channel streamed from a raw NRRD, with open-pass levels.
  const glm::ivec3 dims{70, 52, 30};
  core::Volume dense(dims, core::DataType::kU16, {0.5, 0.5, 1.0});
  for (std::size_t i = 0; i < dense.voxel_count(); ++i) dense.as<std::uint16_t>()[i] = static_cast<std::uint16_t>((i * 37) % 3001);
  dense.compute_range();
  {
    auto writer = io::RawNrrdWriter::create(dir / "base.nrrd", dims, dense.type(), dense.spacing_um(), "the base");
    ASSERT_TRUE(writer.ok()) << writer.error().message;
    ASSERT_TRUE(writer->write(dense.bytes()).ok());
    ASSERT_TRUE(writer->commit().ok());
  }
  io::OpenOptions streaming;
  streaming.stream_above_bytes = 100 << 10;    // the 218 KiB timepoint is streamed
  streaming.streamed_levels_bytes = 20 << 10;  // level 1 (55 KiB) is over it: level 2 (7 KiB) only
  auto opened = io::open_dataset((dir / "base.nrrd").string(), streaming);
  ASSERT_TRUE(opened.ok()) << opened.error().message;
  auto base = (*opened)->timepoint(0);
  ASSERT_TRUE(base.ok());
  const core::Timepoint& tp = **base;
  ASSERT_TRUE(tp.channels.front()->is_streamed());
  ASSERT_GE(tp.levels.size(), 2u);
  ASSERT_TRUE(tp.levels[0].empty()) << "level 1 is over the bound";
  ASSERT_FALSE(tp.levels[1].empty());

  // Invert, written slab by slab where the store wants it, kept as channel 1.
  const fs::path target = (*store)->calculation_path(id, 7);
  EXPECT_EQ(target.parent_path(), dir);
  ASSERT_TRUE(segment::write_calculation(target, segment::ChannelOp::kInvert, *tp.channels.front(), nullptr).ok());
  auto channel = open_streamed_derived_channel(target, tp);
  ASSERT_TRUE(channel.ok()) << channel.error().message;
  ASSERT_TRUE(channel->volume->is_streamed());
  ASSERT_EQ(channel->levels.size(), tp.levels.size());
  auto memory = segment::calculate(segment::ChannelOp::kInvert, dense, nullptr);
  ASSERT_TRUE(memory.ok());
  std::shared_ptr<const core::Volume> expected = std::make_shared<core::Volume>(std::move(*memory));
  const auto chain = core::plan_level_chain(dims, dense.spacing_um(), dense.type(), 1, 0);
  for (std::size_t l = 0; l < tp.levels.size(); ++l) {
    expected = core::downsample_volume(*expected, chain.factors[l + 1]);
    EXPECT_EQ(channel->levels[l] == nullptr, tp.levels[l].empty()) << "level " << l + 1;
    if (!channel->levels[l]) continue;
    ASSERT_EQ(channel->levels[l]->dims(), tp.levels[l].front()->dims());
    EXPECT_EQ(std::memcmp(channel->levels[l]->bytes().data(), expected->bytes().data(), expected->byte_size()), 0)
        << "level " << l + 1 << " equals the in-memory result's";
  }
  const auto grown = grow_timepoint(tp, *channel);
  ASSERT_EQ(grown->channels.size(), 2u);
  ASSERT_EQ(grown->levels.size(), tp.levels.size());
  EXPECT_TRUE(grown->levels[0].empty());
  for (std::size_t l = 1; l < grown->levels.size(); ++l) EXPECT_EQ(grown->levels[l].size(), 2u);
  // A channel without levels (in memory): the grown timepoint has none, the renderer makes them.
  EXPECT_TRUE(grow_timepoint(tp, DerivedChannel{tp.channels.front(), {}, nullptr})->levels.empty());

  (*store)->save_streamed_channel(id, 1, channel->file ? channel->file : std::make_shared<DerivedChannelFile>(target),
                                  "invert(0)");
  (*store)->flush();
  EXPECT_FALSE(fs::exists(target));
  ASSERT_TRUE(fs::exists(dir / (id + ".d1.nrrd")));
  auto stored = (*store)->load_channel(id, 1, dims);
  ASSERT_TRUE(stored.ok()) << stored.error().message;
  EXPECT_EQ(stored->name, "invert(0)");
  ASSERT_FALSE(stored->streamed_file.empty());
  auto reopened = open_streamed_derived_channel(stored->streamed_file, tp);
  ASSERT_TRUE(reopened.ok()) << reopened.error().message;
  EXPECT_EQ(reopened->volume->max_value(), channel->volume->max_value());
  EXPECT_EQ(reopened->file, nullptr) << "a restored channel's file stays where it is";

  // Other dims and an unreadable file: clear errors, no path.
  core::Timepoint other;
  other.channels.push_back(std::make_shared<core::Volume>(glm::ivec3{8, 8, 8}, core::DataType::kU8));
  auto mismatched = open_streamed_derived_channel(stored->streamed_file, other);
  ASSERT_FALSE(mismatched.ok());
  EXPECT_EQ(mismatched.error().code, core::ErrorCode::kInvalidArgument);
  std::ofstream(dir / (id + ".d2.nrrd")) << "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 70 52 30\nencoding: raw\n\nshort";
  auto bad = (*store)->load_channel(id, 2, dims);
  ASSERT_TRUE(bad.ok());
  auto unreadable = open_streamed_derived_channel(bad->streamed_file, tp);
  ASSERT_FALSE(unreadable.ok());
  EXPECT_EQ(unreadable.error().message.find(dir.string()), std::string::npos) << unreadable.error().message;
  EXPECT_EQ(unreadable.error().message.find(id), std::string::npos) << "no state file names";

  // Removing the channel removes its file; a TIFF saved at the same index replaces it.
  (*store)->save_channel(id, 1, nullptr, {});
  (*store)->flush();
  EXPECT_FALSE(fs::exists(dir / (id + ".d1.nrrd")));
  store->reset();
  fs::remove_all(dir);
}

}  // namespace
}  // namespace fluocast::session
