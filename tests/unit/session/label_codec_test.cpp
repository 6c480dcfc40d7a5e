// Protocol <-> label translation (issue #8): presets and explicit passes, every bad parameter
// refused with a clear message, component pages in both orders without overlap, track summaries
// and CSV truncation at a line end.
#include <set>

#include <gtest/gtest.h>

#include "session/label_codec.hpp"

namespace fluocast::session {
namespace {

namespace v1 = fluocast::v1;

TEST(LabelCodec, PresetsAndDefaults) {
  v1::BrainbowParams m;
  auto brainbow = brainbow_params_from_proto(m, LabelPresetUse::kBrainbow);
  ASSERT_TRUE(brainbow.ok());
  EXPECT_EQ(brainbow->seed, 1u);  // 0 means 1
  EXPECT_FLOAT_EQ(brainbow->foreground_threshold, 0.1f);
  EXPECT_EQ(brainbow->passes.size(), label::thesis_brainbow_passes().size());
  auto tracking = brainbow_params_from_proto(m, LabelPresetUse::kTracking);
  ASSERT_TRUE(tracking.ok());
  EXPECT_EQ(tracking->passes.size(), label::tracking_passes().size());
  m.set_preset(v1::LABEL_PRESET_CELLS);
  m.set_seed(9);
  m.set_foreground_threshold(0.0f);  // present and 0 differs from absent
  auto cells = brainbow_params_from_proto(m, LabelPresetUse::kTracking);
  ASSERT_TRUE(cells.ok());
  EXPECT_EQ(cells->seed, 9u);
  EXPECT_FLOAT_EQ(cells->foreground_threshold, 0.0f);
  EXPECT_EQ(cells->passes[0].measure.kind, label::MeasureKind::kCell);
}

TEST(LabelCodec, ExplicitPassesReplaceThePreset) {
  v1::BrainbowParams m;
  auto* p = m.add_passes();
  p->set_measure(v1::LABEL_MEASURE_GRADIENT);
  p->set_sigma(0.7f);
  p->set_iterations(30);
  p->set_size_limit(12);
  auto params = brainbow_params_from_proto(m, LabelPresetUse::kBrainbow);
  ASSERT_TRUE(params.ok()) << params.error().message;
  ASSERT_EQ(params->passes.size(), 1u);
  EXPECT_FLOAT_EQ(params->passes[0].measure.sigma, 0.7f);
  EXPECT_EQ(params->passes[0].iterations, 30);
  EXPECT_EQ(params->passes[0].size_limit, 12u);
}

TEST(LabelCodec, BadParametersAreRefused) {
  auto expect_invalid = [](const v1::BrainbowParams& m, const char* needle) {
    auto r = brainbow_params_from_proto(m, LabelPresetUse::kBrainbow);
    ASSERT_FALSE(r.ok()) << needle;
    EXPECT_EQ(r.error().code, core::ErrorCode::kInvalidArgument);
    EXPECT_NE(r.error().message.find(needle), std::string::npos) << r.error().message;
  };
  v1::BrainbowParams m;
  m.set_foreground_threshold(1.5f);
  expect_invalid(m, "threshold");
  m.set_foreground_threshold(std::numeric_limits<float>::quiet_NaN());
  expect_invalid(m, "threshold");
  m = {};
  m.set_preset(static_cast<v1::LabelPreset>(77));
  expect_invalid(m, "preset");
  m = {};
  auto* p = m.add_passes();
  p->set_iterations(10);
  expect_invalid(m, "measure");  // unspecified measure
  p->set_measure(v1::LABEL_MEASURE_GRADIENT);
  p->set_sigma(-1.0f);
  expect_invalid(m, "pass 1");
  p->set_sigma(0.5f);
  p->set_iterations(0);
  expect_invalid(m, "iterations");
  p->set_iterations(kMaxLiveIterations);
  auto* q = m.add_passes();
  *q = *p;
  expect_invalid(m, "in all passes");
  m = {};
  for (int i = 0; i < 17; ++i) {
    auto* r = m.add_passes();
    r->set_measure(v1::LABEL_MEASURE_CONSTANT);
    r->set_iterations(1);
  }
  expect_invalid(m, "at most 16");
}

label::ComponentTable table_of(int n) {
  label::ComponentTable t;
  for (int i = 1; i <= n; ++i) {
    label::ComponentStats c;
    c.id = static_cast<std::uint32_t>(i);
    c.voxels = static_cast<std::uint64_t>((i * 37) % 11 + 1);  // many equal sizes
    t.components.push_back(c);
    t.foreground_voxels += c.voxels;
  }
  return t;
}

TEST(LabelCodec, PagesCoverEveryComponentOnceInBothOrders) {
  const auto table = table_of(1203);
  label::ColorTable colors;
  for (const auto& c : table.components) colors.entries.push_back({c.id, label::Rgb8(255, 0, 0)});
  for (auto sort : {v1::COMPONENT_SORT_VOXELS, v1::COMPONENT_SORT_ID}) {
    std::set<std::uint32_t> seen;
    std::uint64_t previous = ~0ull;
    std::uint32_t previous_id = 0;
    for (std::uint32_t offset = 0; offset < 1203; offset += kMaxComponentPage) {
      v1::ComponentList list;
      component_page_to_proto(table, colors, sort, offset, 0, &list);
      EXPECT_EQ(list.total_components(), 1203u);
      EXPECT_LE(list.components_size(), static_cast<int>(kMaxComponentPage));
      for (const auto& c : list.components()) {
        EXPECT_TRUE(seen.insert(c.id()).second) << "component " << c.id() << " twice";
        if (sort == v1::COMPONENT_SORT_VOXELS) {
          EXPECT_LE(c.voxels(), previous);
          previous = c.voxels();
        } else {
          EXPECT_GT(c.id(), previous_id);
          previous_id = c.id();
        }
        EXPECT_FLOAT_EQ(c.color().r(), 1.0f);
      }
    }
    EXPECT_EQ(seen.size(), 1203u);
  }
  v1::ComponentList past_end;
  component_page_to_proto(table, colors, v1::COMPONENT_SORT_VOXELS, 5000, 10, &past_end);
  EXPECT_EQ(past_end.components_size(), 0);
  v1::ComponentList capped;
  component_page_to_proto(table, colors, v1::COMPONENT_SORT_ID, 0, 100000, &capped);
  EXPECT_EQ(capped.components_size(), static_cast<int>(kMaxComponentPage));
}

TEST(LabelCodec, TrackSummaryAndCsvTruncation) {
  std::vector<label::Track> tracks = {{1, 0, 4, 0}, {2, 2, 4, 1}};
  std::vector<label::TrackEvent> events = {{label::TrackEventKind::kBirth, 0, 1, 0},
                                           {label::TrackEventKind::kSplit, 2, 2, 1},
                                           {label::TrackEventKind::kDeath, 4, 2, 0}};
  std::vector<label::TrackPoint> points(7);
  v1::Tracks out;
  tracks_to_proto(tracks, points, events, false, &out);
  EXPECT_EQ(out.track_count(), 2u);
  EXPECT_EQ(out.point_count(), 7u);
  EXPECT_EQ(out.births(), 1u);
  EXPECT_EQ(out.splits(), 1u);
  EXPECT_EQ(out.deaths(), 1u);
  EXPECT_EQ(out.merges(), 0u);
  EXPECT_FALSE(out.optimal());
  ASSERT_EQ(out.tracks_size(), 2);
  EXPECT_EQ(out.tracks(1).parent_id(), 1u);

  v1::LabelCsv small;
  csv_to_proto("a,b\n1,2\n", &small);
  EXPECT_FALSE(small.truncated());
  EXPECT_EQ(small.csv(), "a,b\n1,2\n");
  std::string big = "h\n";
  while (big.size() <= kMaxLabelCsvBytes) big += "0123456789,0123456789\n";
  v1::LabelCsv cut;
  csv_to_proto(big, &cut);
  EXPECT_TRUE(cut.truncated());
  EXPECT_LE(cut.csv().size(), kMaxLabelCsvBytes);
  EXPECT_EQ(cut.csv().back(), '\n');
}

}  // namespace
}  // namespace fluocast::session
