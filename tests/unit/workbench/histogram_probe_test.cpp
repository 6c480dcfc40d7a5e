// Histogram binning and the value probe against the double-precision CPU twin of the ray caster
// (tests/reference/render): where the twin's pixel has opacity the probe must find a visible
// sample (DVR), and its MIP value must be the maximum the twin projected.
#include <cmath>
#include <limits>
#include <memory>

#include <gtest/gtest.h>

#include "core/camera.hpp"
#include "core/dataset.hpp"
#include "core/histogram.hpp"
#include "core/scene.hpp"
#include "reference/render/reference_raycaster.hpp"
#include "render/default_scene.hpp"
#include "render/probe.hpp"

namespace fluocast {
namespace {

TEST(Histogram, U8BinsFollowTheValue) {
  core::Volume v({4, 2, 1}, core::DataType::kU8);
  auto d = v.as<std::uint8_t>();
  const std::uint8_t values[] = {0, 0, 1, 127, 128, 254, 255, 255};
  for (int i = 0; i < 8; ++i) d[i] = values[i];
  v.compute_range();
  const auto h = core::compute_histogram(v);
  EXPECT_EQ(h.voxels, 8u);
  EXPECT_EQ(h.counts[0], 2u);
  EXPECT_EQ(h.counts[1], 1u);  // 1/255 * 256 = 1.004
  EXPECT_EQ(h.counts[127], 1u);
  EXPECT_EQ(h.counts[128], 1u);
  EXPECT_EQ(h.counts[254], 1u);
  EXPECT_EQ(h.counts[255], 2u);  // x = 1 lands in the last bin
  std::uint64_t total = 0;
  for (auto c : h.counts) total += c;
  EXPECT_EQ(total, 8u);
  EXPECT_EQ(h.data_min, 0.0);
  EXPECT_EQ(h.data_max, 255.0);
}

TEST(Histogram, U16IsScaledToTheDataMaximum) {
  // 12-bit data: the maximum 4095 maps to x = 1 (SPEC §1 intensity scale), half of it to 0.5.
  core::Volume v({3, 1, 1}, core::DataType::kU16);
  auto d = v.as<std::uint16_t>();
  d[0] = 0;
  d[1] = 2048;
  d[2] = 4095;
  v.compute_range();
  const auto h = core::compute_histogram(v);
  EXPECT_EQ(h.counts[0], 1u);
  EXPECT_EQ(h.counts[128], 1u);
  EXPECT_EQ(h.counts[255], 1u);
  EXPECT_EQ(h.data_max, 4095.0);
}

TEST(Histogram, FloatsHandleNanAndInfinity) {
  core::Volume v({5, 1, 1}, core::DataType::kF32);
  auto d = v.as<float>();
  d[0] = std::numeric_limits<float>::quiet_NaN();
  d[1] = -std::numeric_limits<float>::infinity();
  d[2] = std::numeric_limits<float>::infinity();
  d[3] = 2.0f;
  d[4] = 1.0f;
  v.compute_range();
  const auto h = core::compute_histogram(v);
  EXPECT_EQ(h.counts[0], 2u);    // NaN, -Inf -> 0
  EXPECT_EQ(h.counts[255], 2u);  // +Inf -> the maximum, 2 -> x = 1
  EXPECT_EQ(h.counts[128], 1u);  // 1 / 2
  EXPECT_EQ(core::histogram_bin(std::nan("")), 0);
  EXPECT_EQ(core::histogram_bin(7.0), 255);
  EXPECT_EQ(core::histogram_bin(-1.0), 0);
}

// A blob volume of 24³ voxels with anisotropic spacing: bright ball off-centre, dim background.
std::shared_ptr<const core::Timepoint> blob_timepoint(int channels) {
  auto tp = std::make_shared<core::Timepoint>();
  for (int c = 0; c < channels; ++c) {
    auto v = std::make_shared<core::Volume>(glm::ivec3(24, 20, 16), core::DataType::kU8, glm::dvec3(1.0, 1.0, 2.0));
    auto d = v->as<std::uint8_t>();
    for (int z = 0; z < 16; ++z) {
      for (int y = 0; y < 20; ++y) {
        for (int x = 0; x < 24; ++x) {
          const double dx = x - 9.0 - 4.0 * c, dy = y - 10.0, dz = (z - 8.0) * 2.0;
          const double r = std::sqrt(dx * dx + dy * dy + dz * dz);
          d[v->index(x, y, z)] = static_cast<std::uint8_t>(r < 7.0 ? 230 - 10 * r : 12);
        }
      }
    }
    v->compute_range();
    tp->channels.push_back(v);
  }
  return tp;
}

core::Scene blob_scene(const core::Timepoint& tp, core::RenderMode mode, double yaw) {
  core::DatasetInfo info;
  info.dims = tp.channels[0]->dims();
  info.channel_count = static_cast<int>(tp.channels.size());
  info.timepoint_count = 1;
  info.voxel_size_um = tp.channels[0]->spacing_um();
  for (int c = 0; c < info.channel_count; ++c) info.channels.push_back({"c", {}, {}, glm::vec3(1.0f)});
  core::Scene scene = render::make_default_scene(info, 1.0);
  scene.view.mode = mode;
  core::orbit(scene.view.camera, yaw, 0.35);
  for (auto& ch : scene.channels) {
    ch.low_threshold = 0.3f;  // the dim background is invisible
    ch.soft_threshold = 0.0f;
    ch.color = glm::vec3(1.0f);
  }
  return scene;
}

TEST(Probe, DvrHitsExactlyWhereTheTwinHasOpacity) {
  const auto tp = blob_timepoint(2);
  constexpr int kSize = 32;
  for (double yaw : {0.0, 0.8}) {
    const core::Scene scene = blob_scene(*tp, core::RenderMode::kDvr, yaw);
    const auto reference = reference::render_reference(*tp, scene, kSize, kSize);
    auto frame = render::make_frame_setup(tp.get(), scene, kSize, kSize);
    ASSERT_TRUE(frame.ok()) << frame.error().message;
    int hits = 0;
    int mismatches = 0;
    for (int j = 0; j < kSize; ++j) {
      for (int i = 0; i < kSize; ++i) {
        auto probe = render::probe_pixel(*tp, *frame, {i + 0.5f, j + 0.5f});
        ASSERT_TRUE(probe.ok());
        const bool twin_hit = reference.premultiplied[static_cast<std::size_t>(j) * kSize + i].a > 0.0;
        hits += probe->hit ? 1 : 0;
        mismatches += probe->hit != twin_hit ? 1 : 0;
        if (probe->hit) {
          // The first visible sample is above the threshold in some channel, in the box.
          bool above = false;
          for (const auto& ch : probe->channels) above = above || (ch.hit && ch.x >= 0.3f && ch.t > 0.0f);
          EXPECT_TRUE(above);
          EXPECT_GE(probe->voxel.x, 0);
          EXPECT_LT(probe->voxel.x, 24);
          EXPECT_LT(probe->voxel.z, 16);
        }
      }
    }
    EXPECT_GT(hits, 40) << "the blob covers part of the view";
    // float vs double at the exact threshold crossing may differ on a rare edge ray
    EXPECT_LE(mismatches, kSize * kSize / 200) << "yaw " << yaw;
  }
}

TEST(Probe, DvrFirstSampleIsTheNearestVisibleVoxel) {
  // Looking down the z axis (top view): the first visible sample of a ray through the blob's
  // centre lies on the blob's near surface, between the centre and the eye.
  const auto tp = blob_timepoint(1);
  core::Scene scene = blob_scene(*tp, core::RenderMode::kDvr, 0.0);
  core::DatasetInfo info;
  scene.view.camera = core::standard_camera(core::StandardView::kTop, glm::dvec3(24, 20, 32), 1.0, core::Projection::kOrthographic);
  auto frame = render::make_frame_setup(tp.get(), scene, 64, 64);
  ASSERT_TRUE(frame.ok());
  // World position of the blob centre: voxel (9, 10, 8) -> µm relative to the box centre.
  const glm::vec3 centre((9.5f - 12.0f) * 1.0f, (10.5f - 10.0f) * 1.0f, (8.5f - 8.0f) * 2.0f);
  // Project the centre to the image: ortho, pixel = (dot(p - eye, right)/half + 1)/2 * size.
  const glm::vec3 rel = centre - frame->eye;
  const float px = (glm::dot(rel, frame->right) / frame->half_view.x + 1.0f) * 0.5f * 64.0f;
  const float py = (glm::dot(rel, frame->up) / frame->half_view.y + 1.0f) * 0.5f * 64.0f;
  auto probe = render::probe_pixel(*tp, *frame, {px, py});
  ASSERT_TRUE(probe.ok());
  ASSERT_TRUE(probe->hit);
  const float depth_centre = glm::dot(centre - frame->eye, frame->forward);
  const float depth_hit = glm::dot(probe->position - frame->eye, frame->forward);
  EXPECT_LT(depth_hit, depth_centre);
  EXPECT_GT(depth_hit, depth_centre - 7.5f);  // within the blob's radius (7 µm)
  EXPECT_GE(probe->channels[0].raw, 0.3 * 255.0);
}

TEST(Probe, MipValueIsTheTwinsMaximum) {
  const auto tp = blob_timepoint(1);
  constexpr int kSize = 24;
  core::Scene scene = blob_scene(*tp, core::RenderMode::kMip, 0.5);
  scene.channels[0].low_threshold = 0.0f;  // every sample counts: t = x
  const auto reference = reference::render_reference(*tp, scene, kSize, kSize);
  auto frame = render::make_frame_setup(tp.get(), scene, kSize, kSize);
  ASSERT_TRUE(frame.ok());
  double worst = 0.0;
  for (int j = 0; j < kSize; ++j) {
    for (int i = 0; i < kSize; ++i) {
      auto probe = render::probe_pixel(*tp, *frame, {i + 0.5f, j + 0.5f});
      ASSERT_TRUE(probe.ok());
      // Twin MIP pixel (white, luminance 1, alpha 1): rgb = t_max.
      const double twin = reference.premultiplied[static_cast<std::size_t>(j) * kSize + i].r;
      const double mine = probe->hit ? probe->channels[0].t : 0.0;
      worst = std::max(worst, std::abs(twin - mine));
    }
  }
  EXPECT_LT(worst, 2e-3);
}

TEST(Probe, HiddenChannelsAreReadButNotCast) {
  const auto tp = blob_timepoint(2);
  core::Scene scene = blob_scene(*tp, core::RenderMode::kDvr, 0.0);
  scene.channels[1].visible = false;
  auto probe = render::probe_view(*tp, scene, 32, 32, 0.5, 0.5);
  ASSERT_TRUE(probe.ok());
  ASSERT_EQ(probe->channels.size(), 2u);
  EXPECT_TRUE(probe->channels[0].cast);
  EXPECT_FALSE(probe->channels[1].cast);
  EXPECT_FALSE(probe->channels[1].hit);
  if (probe->hit) {
    EXPECT_GT(probe->channels[1].raw, 0.0);  // the value there is still reported
  }
}

TEST(Probe, BadPositionsAreErrors) {
  const auto tp = blob_timepoint(1);
  const core::Scene scene = blob_scene(*tp, core::RenderMode::kDvr, 0.0);
  EXPECT_FALSE(render::probe_view(*tp, scene, 32, 32, -0.1, 0.5).ok());
  EXPECT_FALSE(render::probe_view(*tp, scene, 32, 32, 0.5, std::nan("")).ok());
  EXPECT_FALSE(render::probe_view(*tp, scene, 0, 32, 0.5, 0.5).ok());
  auto miss = render::probe_view(*tp, scene, 32, 32, 0.0, 0.0);  // a corner, outside the blob
  ASSERT_TRUE(miss.ok());
  EXPECT_FALSE(miss->hit);
}

}  // namespace
}  // namespace fluocast
