// Numerical stability (issue #4 point 11): degenerate volumes and extreme parameters render
// without GL errors, without NaN/Inf in the float image, and still agree with the CPU twin.
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <random>
#include <string>

#include "gl_test_support.hpp"
#include "reference/render/reference_raycaster.hpp"

namespace fluocast::render {
namespace {

using testing::CapturedLog;
using testing::render_sync;

std::shared_ptr<const core::Timepoint> one_channel(std::shared_ptr<core::Volume> v) {
  v->compute_range();
  auto tp = std::make_shared<core::Timepoint>();
  tp->channels.push_back(std::move(v));
  return tp;
}

// A blob with noise, in any type and shape.
std::shared_ptr<core::Volume> blob(glm::ivec3 dims, core::DataType type, glm::dvec3 spacing, std::uint32_t seed = 7) {
  auto v = std::make_shared<core::Volume>(dims, type, spacing);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> noise(0.0, 0.15);
  for (int z = 0; z < dims.z; ++z)
    for (int y = 0; y < dims.y; ++y)
      for (int x = 0; x < dims.x; ++x) {
        const glm::dvec3 p = (glm::dvec3(x, y, z) + 0.5) / glm::dvec3(dims) - 0.5;
        const double value = std::clamp(std::exp(-glm::dot(p, p) * 12.0) + noise(rng), 0.0, 1.0);
        const std::size_t i = v->index(x, y, z);
        switch (type) {
          case core::DataType::kU8: v->as<std::uint8_t>()[i] = static_cast<std::uint8_t>(value * 255.0); break;
          case core::DataType::kU16: v->as<std::uint16_t>()[i] = static_cast<std::uint16_t>(value * 4095.0); break;
          case core::DataType::kF32: v->as<float>()[i] = static_cast<float>(value * 1000.0); break;
        }
      }
  return v;
}

struct StressCase {
  std::string name;
  std::function<std::shared_ptr<const core::Timepoint>()> volume;
  std::function<void(core::Scene&)> tweak;
};

class RenderStress : public ::testing::TestWithParam<StressCase> {
 protected:
  static void SetUpTestSuite() {
    log_ = std::make_shared<CapturedLog>();
    RenderThreadOptions options;
    options.check_float_image = true;
    thread_ = testing::start_thread(log_, options);
  }
  static void TearDownTestSuite() {
    thread_.reset();
    log_.reset();
  }
  static inline std::shared_ptr<CapturedLog> log_;
  static inline std::unique_ptr<RenderThread> thread_;
};

TEST_P(RenderStress, StaysFiniteAndMatchesTheTwin) {
  ASSERT_NE(thread_, nullptr);
  const StressCase& c = GetParam();
  auto tp = c.volume();
  const core::Volume& v = *tp->channels.front();
  const glm::dvec3 extent = glm::dvec3(v.dims()) * v.spacing_um();
  for (core::RenderMode mode : {core::RenderMode::kDvr, core::RenderMode::kMip}) {
    for (core::Projection projection : {core::Projection::kOrthographic, core::Projection::kPerspective}) {
      core::Scene scene;
      scene.channels.resize(1);
      scene.channels[0].color = {0.9f, 0.8f, 0.3f};
      scene.view.mode = mode;
      scene.view.camera = core::standard_camera(core::StandardView::kTop, extent, 1.0, projection);
      core::orbit(scene.view.camera, 0.4, 0.6);
      if (c.tweak) c.tweak(scene);
      const auto nonfinite_before = thread_->stats().nonfinite_values;
      auto gpu = render_sync(*thread_, tp, scene, 24, 24);
      ASSERT_TRUE(gpu.ok()) << gpu.error().message;
      EXPECT_EQ(thread_->stats().nonfinite_values, nonfinite_before) << "NaN/Inf in the float image";
      const auto cpu = reference::render_reference(*tp, scene, 24, 24);
      for (const auto& px : cpu.premultiplied) {
        ASSERT_TRUE(std::isfinite(px.r) && std::isfinite(px.g) && std::isfinite(px.b) && std::isfinite(px.a));
        ASSERT_GE(px.a, 0.0);
        ASSERT_LE(px.a, 1.0 + 1e-9);
      }
      const auto diff = reference::compare_rgba8(gpu.value()->rgba, cpu.rgba);
      std::printf("[stress] %-26s %s %s psnr %.1f dB max_abs %.0f\n", c.name.c_str(),
                  mode == core::RenderMode::kMip ? "mip" : "dvr",
                  projection == core::Projection::kPerspective ? "persp" : "ortho", diff.psnr_db, diff.max_abs);
      // Degenerate inputs sit on edges (sample exactly at a face, steep TF ramps): a looser bound.
      EXPECT_GE(diff.psnr_db, 30.0);
      EXPECT_LE(diff.fraction_over, 0.02);
    }
  }
  EXPECT_EQ(thread_->stats().gl_errors, 0u);
  EXPECT_FALSE(log_->contains("GL error"));
}

std::vector<StressCase> stress_cases() {
  const glm::dvec3 iso{1.0, 1.0, 1.0};
  std::vector<StressCase> v;
  v.push_back({"one_slice", [=] { return one_channel(blob({16, 16, 1}, core::DataType::kU16, iso)); }, {}});
  v.push_back({"one_voxel", [=] {
                 auto vol = std::make_shared<core::Volume>(glm::ivec3{1, 1, 1}, core::DataType::kU8, iso);
                 vol->as<std::uint8_t>()[0] = 200;
                 return one_channel(vol);
               }, {}});
  v.push_back({"constant", [=] {
                 auto vol = std::make_shared<core::Volume>(glm::ivec3{8, 8, 8}, core::DataType::kU16, iso);
                 for (auto& x : vol->as<std::uint16_t>()) x = 1000;
                 return one_channel(vol);
               }, {}});
  v.push_back({"all_zero", [=] { return one_channel(std::make_shared<core::Volume>(glm::ivec3{8, 8, 8}, core::DataType::kU16, iso)); }, {}});
  v.push_back({"12_of_16_bits", [=] { return one_channel(blob({12, 12, 12}, core::DataType::kU16, iso)); }, {}});
  v.push_back({"spacing_1_to_100", [=] { return one_channel(blob({12, 12, 3}, core::DataType::kU8, {0.1, 0.1, 10.0})); }, {}});
  v.push_back({"float_nan_inf", [=] {
                 auto vol = blob({10, 10, 10}, core::DataType::kF32, iso);
                 auto f = vol->as<float>();
                 for (std::size_t i = 0; i < f.size(); i += 7) f[i] = std::numeric_limits<float>::quiet_NaN();
                 for (std::size_t i = 3; i < f.size(); i += 11) f[i] = std::numeric_limits<float>::infinity();
                 for (std::size_t i = 5; i < f.size(); i += 13) f[i] = -std::numeric_limits<float>::infinity();
                 return one_channel(vol);
               }, {}});
  auto demo_blob = [=] { return one_channel(blob({12, 12, 12}, core::DataType::kU8, iso)); };
  v.push_back({"gamma_0_1", demo_blob, [](core::Scene& s) { s.channels[0].gamma = 0.1f; }});
  v.push_back({"gamma_4", demo_blob, [](core::Scene& s) { s.channels[0].gamma = 4.0f; }});
  v.push_back({"equal_thresholds", demo_blob, [](core::Scene& s) {
                 s.channels[0].low_threshold = 0.5f;
                 s.channels[0].high_threshold = 0.5f;
               }});
  v.push_back({"equal_thresholds_soft", demo_blob, [](core::Scene& s) {
                 s.channels[0].low_threshold = 0.4f;
                 s.channels[0].high_threshold = 0.4f;
                 s.channels[0].soft_threshold = 0.2f;
               }});
  v.push_back({"b_low_equals_b_high", demo_blob, [](core::Scene& s) {
                 s.channels[0].boundary_low = 0.3f;
                 s.channels[0].boundary_high = 0.3f;
                 s.channels[0].boundary_max = 0.6f;
               }});
  v.push_back({"equal_offsets", demo_blob, [](core::Scene& s) {
                 s.channels[0].offset_low = 0.5f;
                 s.channels[0].offset_high = 0.5f;
               }});
  v.push_back({"luminance_100", demo_blob, [](core::Scene& s) { s.channels[0].luminance = 100.0f; }});
  v.push_back({"sample_rate_0_1", demo_blob, [](core::Scene& s) { s.view.sample_distance_voxels = 0.1f; }});
  v.push_back({"sample_rate_10", demo_blob, [](core::Scene& s) { s.view.sample_distance_voxels = 10.0f; }});
  v.push_back({"shading_full_shininess_0", demo_blob, [](core::Scene& s) {
                 s.channels[0].shading = true;
                 s.channels[0].shading_strength = 1.0f;
                 s.channels[0].shininess = 0.0f;
               }});
  return v;
}

INSTANTIATE_TEST_SUITE_P(Render, RenderStress, ::testing::ValuesIn(stress_cases()),
                         [](const ::testing::TestParamInfo<StressCase>& info) { return info.param.name; });

}  // namespace
}  // namespace fluocast::render
