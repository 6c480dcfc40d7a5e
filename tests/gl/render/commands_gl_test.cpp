// `fluocast render` and `fluocast bench` end to end on a small demo (the command functions are
// compiled into this test; main.cpp only dispatches to them).
#include <png.h>

#include <cstdio>
#include <algorithm>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "app/commands.hpp"
#include "core/demo_dataset.hpp"

namespace fluocast::app {
namespace {

struct Run {
  int rc = 0;
  std::string out;
  std::string err;
};

Run run(int (*command)(Args, std::ostream&, std::ostream&), std::vector<std::string_view> args) {
  std::ostringstream out;
  std::ostringstream err;
  Run r;
  r.rc = command(Args(args.data(), args.size()), out, err);
  r.out = out.str();
  r.err = err.str();
  return r;
}

struct Png {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> rgba;
};

Png read_png(const std::string& path) {
  png_image image;
  std::memset(&image, 0, sizeof image);
  image.version = PNG_IMAGE_VERSION;
  Png png;
  if (png_image_begin_read_from_file(&image, path.c_str()) == 0) return png;
  image.format = PNG_FORMAT_RGBA;
  png.rgba.resize(PNG_IMAGE_SIZE(image));
  if (png_image_finish_read(&image, nullptr, png.rgba.data(), 0, nullptr) == 0) return {};
  png.width = static_cast<int>(image.width);
  png.height = static_cast<int>(image.height);
  return png;
}

class Commands : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("fluocast_render_cmd_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::string path(const char* name) const { return (dir_ / name).string(); }
  std::filesystem::path dir_;
};

TEST_F(Commands, RenderWritesAPngOfTheRequestedSize) {
  const std::string out = path("mip.png");
  auto r = run(run_render, {"--demo-dims", "48x40x12", "--mode", "mip", "--width", "40", "--height", "24", "--out", out});
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_NE(r.out.find("wrote"), std::string::npos);
  Png png = read_png(out);
  ASSERT_EQ(png.width, 40);
  ASSERT_EQ(png.height, 24);
  long sum = 0;
  for (std::size_t i = 0; i < png.rgba.size(); ++i) {
    if (i % 4 != 3) sum += png.rgba[i];
  }
  EXPECT_GT(sum, 0) << "the demo MIP is not black";
}

TEST_F(Commands, FitExactTopViewMapsPixelsToVoxels) {
  const std::string out = path("fit.png");
  auto r = run(run_render, {"--demo-dims", "36x20x8", "--mode", "mip", "--view", "top", "--fit", "exact", "--out", out});
  ASSERT_EQ(r.rc, 0) << r.err;
  Png png = read_png(out);
  EXPECT_EQ(png.width, 36);
  EXPECT_EQ(png.height, 20);
}

// --raw with an exact top view is a numpy-style max projection along z of the stored values.
TEST_F(Commands, RawTopViewEqualsTheMaximumProjection) {
  const std::string out = path("raw.png");
  auto r = run(run_render, {"--demo-dims", "24x16x6", "--raw", "--channel", "1", "--view", "top", "--fit", "exact",
                            "--out", out});
  ASSERT_EQ(r.rc, 0) << r.err;
  png_image image;
  std::memset(&image, 0, sizeof image);
  image.version = PNG_IMAGE_VERSION;
  ASSERT_NE(png_image_begin_read_from_file(&image, out.c_str()), 0);
  image.format = PNG_FORMAT_LINEAR_Y;
  std::vector<std::uint16_t> values(PNG_IMAGE_SIZE(image) / 2);
  ASSERT_NE(png_image_finish_read(&image, nullptr, values.data(), 0, nullptr), 0);
  ASSERT_EQ(image.width, 24u);
  ASSERT_EQ(image.height, 16u);
  core::DemoOptions options;
  options.dims = {24, 16, 6};
  auto dataset = core::make_demo_dataset(options);
  const core::Volume& v = *dataset->timepoint(0).value()->channels[1];
  int mismatches = 0;
  for (int y = 0; y < 16; ++y) {
    for (int x = 0; x < 24; ++x) {
      double expected = 0.0;
      for (int z = 0; z < 6; ++z) expected = std::max(expected, v.raw(x, y, z));
      // PNG rows run top-down; the top view's rows follow +y from the image top.
      if (values[static_cast<std::size_t>(y) * 24 + x] != static_cast<std::uint16_t>(expected)) ++mismatches;
    }
  }
  EXPECT_EQ(mismatches, 0);
  EXPECT_EQ(run(run_render, {"--demo", "--raw", "--out", path("raw.jpg")}).rc, 2) << "raw needs a PNG";
}

TEST_F(Commands, RenderWritesAJpeg) {
  const std::string out = path("dvr.jpg");
  auto r = run(run_render, {"--demo-dims", "32x32x8", "--width", "32", "--height", "32", "--view", "front", "--projection",
                            "perspective", "--quality", "80", "--out", out});
  ASSERT_EQ(r.rc, 0) << r.err;
  std::ifstream file(out, std::ios::binary);
  unsigned char magic[3] = {0, 0, 0};
  file.read(reinterpret_cast<char*>(magic), 3);
  EXPECT_EQ(magic[0], 0xFF);
  EXPECT_EQ(magic[1], 0xD8);
  EXPECT_EQ(magic[2], 0xFF);
}

TEST_F(Commands, RenderRejectsBadArgumentsAndInputs) {
  EXPECT_EQ(run(run_render, {"--demo", "--out", path("x.bmp")}).rc, 2);
  EXPECT_EQ(run(run_render, {"--demo", "--width", "0", "--out", path("x.png")}).rc, 2);
  EXPECT_EQ(run(run_render, {"--demo", "--mode", "xray", "--out", path("x.png")}).rc, 2);
  EXPECT_EQ(run(run_render, {"--out", path("x.png")}).rc, 2) << "no data source";
  EXPECT_EQ(run(run_render, {"--demo", "--fit", "exact", "--view", "front", "--out", path("x.png")}).rc, 2);
  EXPECT_EQ(run(run_render, {"--demo", "--bogus"}).rc, 2);
  EXPECT_EQ(run(run_render, {"--demo-dims", "1x1x1", "--out", path("x.png")}).rc, 2);
  auto missing = run(run_render, {"--dataset", path("does-not-exist.tif"), "--out", path("x.png")});
  EXPECT_EQ(missing.rc, 1);
  EXPECT_FALSE(missing.err.empty());
  auto channel = run(run_render, {"--demo-dims", "8x8x4", "--channel", "7", "--out", path("x.png")});
  EXPECT_EQ(channel.rc, 1);
  EXPECT_NE(channel.err.find("channel 7"), std::string::npos);
  auto unwritable = run(run_render, {"--demo-dims", "8x8x4", "--width", "8", "--height", "8", "--out",
                                     path("no-such-dir/x.png")});
  EXPECT_EQ(unwritable.rc, 1);
  EXPECT_FALSE(std::filesystem::exists(path("x.png")));
}

TEST_F(Commands, BenchPrintsJsonWithRenderEncodeAndBytes) {
  auto r = run(run_bench, {"render", "--demo-dims", "32x32x8", "--width", "48", "--height", "32", "--frames", "2",
                           "--mode", "mip"});
  ASSERT_EQ(r.rc, 0) << r.err;
  for (const char* key : {"\"render_ms_median\"", "\"encode_ms_median\"", "\"bytes_per_frame\"", "\"renderer\"",
                          "\"width\": 48", "\"height\": 32", "\"frames\": 2", "\"mode\": \"mip\""}) {
    EXPECT_NE(r.out.find(key), std::string::npos) << key << " in\n" << r.out;
  }
  const std::string out = path("bench.json");
  ASSERT_EQ(run(run_bench, {"--demo-dims", "16x16x4", "--width", "16", "--height", "16", "--frames", "1", "--out", out}).rc, 0);
  EXPECT_TRUE(std::filesystem::file_size(out) > 0);
  EXPECT_EQ(run(run_bench, {"--width", "16"}).rc, 2) << "width without height";
  EXPECT_EQ(run(run_bench, {"--frames", "0"}).rc, 2);
}

TEST_F(Commands, RenderTakesASceneInProtobufJson) {
  // --print-scene writes the complete scene; edited and given back with --scene it is rendered.
  auto printed = run(run_render, {"--demo-dims", "40x40x12", "--mode", "mip", "--width", "32", "--height", "32", "--print-scene"});
  ASSERT_EQ(printed.rc, 0) << printed.err;
  ASSERT_NE(printed.out.find("\"channels\""), std::string::npos);
  const std::string plain_png = path("plain.png");
  ASSERT_EQ(run(run_render, {"--demo-dims", "40x40x12", "--mode", "mip", "--width", "32", "--height", "32", "--out", plain_png}).rc, 0);
  const std::string scene_path = path("scene.json");
  {
    std::ofstream(scene_path) << printed.out;
  }
  const std::string same_png = path("same.png");
  auto same = run(run_render, {"--demo-dims", "40x40x12", "--scene", scene_path.c_str(), "--width", "32", "--height", "32", "--out", same_png});
  ASSERT_EQ(same.rc, 0) << same.err;
  EXPECT_EQ(read_png(same_png).rgba, read_png(plain_png).rgba) << "the printed scene is the scene rendered";
  // Hide channel 0 and 1 in the file: the image changes.
  std::string edited = printed.out;
  for (int k = 0; k < 2; ++k) {
    const auto at = edited.find("\"visible\": true");
    ASSERT_NE(at, std::string::npos);
    edited.replace(at, std::strlen("\"visible\": true"), "\"visible\": false");
  }
  {
    std::ofstream(scene_path) << edited;
  }
  const std::string edited_png = path("edited.png");
  auto r = run(run_render, {"--demo-dims", "40x40x12", "--scene", scene_path.c_str(), "--width", "32", "--height", "32", "--out", edited_png});
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_NE(read_png(edited_png).rgba, read_png(plain_png).rgba);
  // Bad files: a clear message, exit 1, no image.
  for (const char* bad : {"{not json", "{\"chanels\": []}", "{\"channels\": [{}]}"}) {
    {
      std::ofstream(scene_path) << bad;
    }
    const std::string bad_png = path("bad.png");
    auto b = run(run_render, {"--demo-dims", "40x40x12", "--scene", scene_path.c_str(), "--out", bad_png});
    EXPECT_EQ(b.rc, 1) << bad;
    EXPECT_NE(b.err.find("scene"), std::string::npos) << b.err;
    EXPECT_FALSE(std::filesystem::exists(bad_png));
  }
  auto missing = run(run_render, {"--demo-dims", "40x40x12", "--scene", path("nope.json").c_str(), "--out", path("x.png").c_str()});
  EXPECT_EQ(missing.rc, 1);
}

}  // namespace
}  // namespace fluocast::app
