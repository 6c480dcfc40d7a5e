#include <gtest/gtest.h>

#include <random>

#include "label/components.hpp"
#include "reference_label.hpp"

namespace fluocast::label {
namespace {

LabelVolume random_mask(glm::ivec3 d, double density, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::bernoulli_distribution on(density);
  LabelVolume m(d, {1, 1, 1});
  for (auto& id : m.ids) id = on(rng) ? 1u : 0u;
  return m;
}

TEST(Components, UnionFindMatchesFloodFill) {
  for (std::uint32_t seed = 1; seed <= 4; ++seed) {
    const auto mask = random_mask({17, 13, 9}, 0.3 + 0.05 * seed, seed);
    for (auto [conn, n] : {std::pair{Connectivity::k6, 6}, std::pair{Connectivity::k26, 26}}) {
      auto cc = connected_components(mask, conn);
      ASSERT_TRUE(cc.ok());
      EXPECT_EQ(cc->ids, reference::flood_fill_components(mask, n).ids) << "seed " << seed << " conn " << n;
    }
    EXPECT_EQ(connected_components(mask, Connectivity::k26)->ids, reference::union_find_components(mask).ids);
  }
}

TEST(Components, SplitById) {
  LabelVolume l({6, 1, 1}, {1, 1, 1});
  l.ids = {5, 5, 7, 7, 0, 5};
  EXPECT_EQ(connected_components(l, Connectivity::k6, false)->ids, (std::vector<std::uint32_t>{1, 1, 1, 1, 0, 2}));
  EXPECT_EQ(connected_components(l, Connectivity::k6, true)->ids, (std::vector<std::uint32_t>{1, 1, 2, 2, 0, 3}));
  EXPECT_EQ(compact_ids(l).ids, (std::vector<std::uint32_t>{1, 1, 2, 2, 0, 1}));
}

TEST(Components, StatisticsAreExact) {
  core::Volume intensity({4, 3, 2}, core::DataType::kU16, {0.5, 0.5, 2.0});
  LabelVolume l({4, 3, 2}, {0.5, 0.5, 2.0});
  // ID 9: voxels (1,1,0) value 100 and (2,1,1) value 300. ID 4: (0,0,0) value 7.
  l.ids[l.index(1, 1, 0)] = 9;
  l.ids[l.index(2, 1, 1)] = 9;
  l.ids[l.index(0, 0, 0)] = 4;
  intensity.as<std::uint16_t>()[l.index(1, 1, 0)] = 100;
  intensity.as<std::uint16_t>()[l.index(2, 1, 1)] = 300;
  intensity.as<std::uint16_t>()[l.index(0, 0, 0)] = 7;
  intensity.compute_range();
  auto t = analyze_components(l, &intensity);
  ASSERT_TRUE(t.ok());
  ASSERT_EQ(t->count(), 2u);
  EXPECT_EQ(t->foreground_voxels, 3u);
  const ComponentStats* c = t->find(9);
  ASSERT_NE(c, nullptr);
  EXPECT_EQ(c->voxels, 2u);
  EXPECT_DOUBLE_EQ(c->volume_um3, 2 * 0.5 * 0.5 * 2.0);
  EXPECT_DOUBLE_EQ(c->centroid_um.x, (1.5 + 0.5) * 0.5);
  EXPECT_DOUBLE_EQ(c->centroid_um.y, 1.5 * 0.5);
  EXPECT_DOUBLE_EQ(c->centroid_um.z, (0.5 + 0.5) * 2.0);
  EXPECT_EQ(c->bbox_min, glm::ivec3(1, 1, 0));
  EXPECT_EQ(c->bbox_max, glm::ivec3(2, 1, 1));
  EXPECT_DOUBLE_EQ(c->mean_intensity, 200.0);
  EXPECT_DOUBLE_EQ(c->min_intensity, 100.0);
  EXPECT_DOUBLE_EQ(c->max_intensity, 300.0);
  EXPECT_EQ(t->find(4)->voxels, 1u);
  EXPECT_EQ(t->find(5), nullptr);

  const std::string csv = components_csv(*t);
  EXPECT_EQ(csv.substr(0, csv.find('\n')),
            "id,voxels,volume_um3,centroid_x_um,centroid_y_um,centroid_z_um,bbox_min_x,bbox_min_y,bbox_min_z,"
            "bbox_max_x,bbox_max_y,bbox_max_z,mean_intensity,min_intensity,max_intensity");
  EXPECT_NE(csv.find("\n4,1,0.5,0.2500,0.2500,1.0000,0,0,0,0,0,0,7,7,7\n"), std::string::npos) << csv;
  EXPECT_NE(csv.find("\n9,2,1,"), std::string::npos);

  remove_small_components(l, *t, 2);
  EXPECT_EQ(l.ids[l.index(0, 0, 0)], 0u);
  EXPECT_EQ(l.ids[l.index(1, 1, 0)], 9u);
}

TEST(Components, DegenerateAndBadInput) {
  LabelVolume empty({3, 3, 3}, {1, 1, 1});
  EXPECT_EQ(connected_components(empty, Connectivity::k26)->ids, empty.ids);
  EXPECT_EQ(analyze_components(empty)->count(), 0u);
  LabelVolume full({5, 4, 1}, {1, 1, 1});
  for (auto& id : full.ids) id = 3;
  auto cc = connected_components(full, Connectivity::k6);
  for (auto id : cc->ids) EXPECT_EQ(id, 1u);
  LabelVolume one({1, 1, 1}, {1, 1, 1});
  one.ids[0] = 77;
  EXPECT_EQ(analyze_components(one)->find(77)->voxels, 1u);

  LabelVolume broken({2, 2, 2}, {1, 1, 1});
  broken.ids.pop_back();
  EXPECT_EQ(connected_components(broken, Connectivity::k6).error().code, core::ErrorCode::kInvalidArgument);
  LabelVolume bad_spacing({2, 2, 2}, {1, 0, 1});
  EXPECT_FALSE(analyze_components(bad_spacing).ok());
  core::Volume other({3, 2, 2}, core::DataType::kU8);
  EXPECT_FALSE(analyze_components(full, &other).ok());
  core::Volume v({2, 2, 2}, core::DataType::kU8);
  EXPECT_FALSE(threshold_mask(v, -0.1f).ok());
  EXPECT_EQ(threshold_mask(v, 0.0f)->ids, std::vector<std::uint32_t>(8, 1u));
}

}  // namespace
}  // namespace fluocast::label
