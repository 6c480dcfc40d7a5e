// Brainbow and components on a real confocal stack (NEUBIAS DNA stain, 133×130×45, 16-bit);
// skipped when /work/shared/data/real is absent.
#include <gtest/gtest.h>

#include <filesystem>

#include "io/open_dataset.hpp"
#include "label/brainbow.hpp"
#include "label/components.hpp"

namespace fluocast::label {
namespace {

constexpr const char* kNucleus = "/work/shared/data/real/neubias/xyzc_16bit__dna_conf_wf.tif";

TEST(RealData, ConfocalNucleusBrainbowAndComponents) {
  if (!std::filesystem::exists(kNucleus)) GTEST_SKIP() << "real data folder absent";
  auto dataset = io::open_dataset(kNucleus);
  ASSERT_TRUE(dataset.ok()) << dataset.error().message;
  auto tp = (*dataset)->timepoint(0);
  ASSERT_TRUE(tp.ok()) << tp.error().message;
  const core::Volume& confocal = *(*tp)->channels[0];
  ASSERT_EQ(confocal.dims(), glm::ivec3(133, 130, 45));

  // Connected components of the bright nucleus: one dominant component, physically sized.
  const auto mask = threshold_mask(confocal, 0.25f).value();
  const auto cc = connected_components(mask, Connectivity::k26).value();
  const auto table = analyze_components(cc, &confocal).value();
  ASSERT_GE(table.count(), 1u);
  const ComponentStats* largest = &table.components[0];
  for (const auto& c : table.components)
    if (c.voxels > largest->voxels) largest = &c;
  EXPECT_GE(double(largest->voxels), 0.8 * double(table.foreground_voxels));
  const glm::dvec3 s = confocal.spacing_um();
  EXPECT_NEAR(largest->volume_um3, double(largest->voxels) * s.x * s.y * s.z, 1e-6);
  EXPECT_GT(largest->mean_intensity, 0.25 * confocal.max_value());

  // Brainbow with the thesis passes, cut short: reproducible, background kept, IDs spread.
  BrainbowParams p;
  p.seed = 5;
  p.foreground_threshold = 0.25f;
  p.passes = thesis_brainbow_passes();
  for (auto& pass : p.passes) pass.iterations = 20;
  auto a = run_brainbow_cpu(confocal, p);
  auto b = run_brainbow_cpu(confocal, p);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_EQ(a->ids, b->ids);
  for (std::size_t i = 0; i < a->ids.size(); ++i) ASSERT_EQ(a->ids[i] != 0, mask.ids[i] != 0);
  const auto labels = analyze_components(*a).value();
  EXPECT_GE(labels.count(), 2u);
  EXPECT_LT(labels.count(), table.foreground_voxels / 10);  // merging happened
  std::printf("nucleus: %zu foreground voxels, %zu CCL components (largest %llu voxels, %.1f um3); Brainbow %zu labels\n",
              static_cast<std::size_t>(table.foreground_voxels), table.count(),
              static_cast<unsigned long long>(largest->voxels), largest->volume_um3, labels.count());
}

// The tracking default on the real nucleus (one cell): a handful of labels, where Fig. 5.14's
// printed settings leave it in thousands of pieces (measured: 8,131 vs 3 labels, the largest
// holding 42 % of the foreground; its chromatin texture still splits it in a few parts).
TEST(RealData, TrackingPresetKeepsTheNucleusWhole) {
  if (!std::filesystem::exists(kNucleus)) GTEST_SKIP() << "real data folder absent";
  auto dataset = io::open_dataset(kNucleus);
  ASSERT_TRUE(dataset.ok()) << dataset.error().message;
  const core::Volume& confocal = *(*(*dataset)->timepoint(0))->channels[0];
  BrainbowParams p;
  p.foreground_threshold = 0.25f;
  auto largest_share = [&](const std::vector<MergePass>& passes, std::size_t* count) {
    p.passes = passes;
    auto labels = run_brainbow_cpu(confocal, p);
    EXPECT_TRUE(labels.ok());
    const auto table = analyze_components(*labels).value();
    std::uint64_t largest = 0;
    for (const auto& c : table.components) largest = std::max(largest, c.voxels);
    *count = table.count();
    return double(largest) / double(std::max<std::uint64_t>(table.foreground_voxels, 1));
  };
  std::size_t old_count = 0, new_count = 0;
  const double old_share = largest_share(thesis_cell_passes(), &old_count);
  const double new_share = largest_share(tracking_passes(), &new_count);
  std::printf("nucleus: cells preset %zu labels (largest %.2f), tracking preset %zu labels (largest %.2f)\n", old_count,
              old_share, new_count, new_share);
  EXPECT_LE(new_count, 5u);
  EXPECT_GT(old_count, 100 * new_count);
  EXPECT_GE(new_share, 0.3);
  EXPECT_GT(new_share, old_share);
}

}  // namespace
}  // namespace fluocast::label
