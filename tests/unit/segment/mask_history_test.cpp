// Undo/redo restores exact masks; the history stays bounded.
#include <gtest/gtest.h>

#include "segment/mask_history.hpp"

namespace fluocast::segment {
namespace {

core::Volume mask_with(int seed, glm::ivec3 dims = {16, 8, 4}) {
  core::Volume v(dims, core::DataType::kU8, {0.3, 0.3, 1.0});
  auto m = v.as<std::uint8_t>();
  for (std::size_t i = 0; i < m.size(); ++i) m[i] = ((i / 7 + seed) % 5 == 0) ? static_cast<std::uint8_t>(i * 37 + seed) : 0;
  return v;
}

bool same(const core::Volume& a, const core::Volume& b) {
  return a.dims() == b.dims() && std::equal(a.bytes().begin(), a.bytes().end(), b.bytes().begin());
}

TEST(MaskHistory, UndoRedoRestoreExactMasks) {
  MaskHistory h;
  const auto m0 = mask_with(0);
  const auto m1 = mask_with(1);
  const auto m2 = mask_with(2);
  ASSERT_TRUE(h.record(m0).ok());  // stroke 1: m0 → m1
  ASSERT_TRUE(h.record(m1).ok());  // stroke 2: m1 → m2
  auto u = h.undo(m2);
  ASSERT_TRUE(u.ok());
  EXPECT_TRUE(same(*u, m1));
  EXPECT_EQ(u->spacing_um(), m1.spacing_um());
  u = h.undo(m1);
  ASSERT_TRUE(u.ok());
  EXPECT_TRUE(same(*u, m0));
  EXPECT_FALSE(h.undo(m0).ok());
  auto r = h.redo(m0);
  ASSERT_TRUE(r.ok());
  EXPECT_TRUE(same(*r, m1));
  // A new stroke drops the redo branch.
  ASSERT_TRUE(h.record(m1).ok());
  EXPECT_FALSE(h.can_redo());
  EXPECT_FALSE(h.redo(m1).ok());
}

TEST(MaskHistory, IsBoundedByStepsAndBytes) {
  MaskHistory h({3, 1u << 30});
  for (int i = 0; i < 10; ++i) ASSERT_TRUE(h.record(mask_with(i)).ok());
  EXPECT_EQ(h.undo_steps(), 3u);
  MaskHistory tiny({100, 10});
  ASSERT_TRUE(tiny.record(mask_with(0)).ok());
  EXPECT_EQ(tiny.undo_steps(), 0u);  // a snapshot over the byte budget is dropped
}

TEST(MaskHistory, LongRunsCompress) {
  MaskHistory h;
  core::Volume empty({64, 64, 64}, core::DataType::kU8);
  ASSERT_TRUE(h.record(empty).ok());
  EXPECT_LT(h.bytes(), 64u * 64 * 64 / 100);
}

TEST(MaskHistory, RejectsNonMasks) {
  MaskHistory h;
  EXPECT_FALSE(h.record(core::Volume({2, 2, 2}, core::DataType::kU16)).ok());
  EXPECT_FALSE(h.record(core::Volume{}).ok());
}

}  // namespace
}  // namespace fluocast::segment
