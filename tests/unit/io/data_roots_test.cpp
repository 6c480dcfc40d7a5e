// DataRoots: root-relative paths only, nothing outside a root, listing of openable datasets.
#include <gtest/gtest.h>

#include "io/data_roots.hpp"
#include "tiff_writer.hpp"

namespace fluocast::io {
namespace {

TEST(DataRoots, ResolvesInsideAndRefusesEscapes) {
  test::TempDir outside, dir;
  test::write_bytes(outside / "secret.tif", "x");
  std::filesystem::create_directories(dir / "a");
  test::write_bytes(dir / "a" / "cells.tif", "x");
  std::filesystem::create_symlink(outside / "secret.tif", dir / "a" / "link.tif");
  auto roots = DataRoots::create({dir.path()});
  ASSERT_TRUE(roots.ok());
  auto ok = roots->resolve("a/cells.tif");
  ASSERT_TRUE(ok.ok()) << ok.error().message;
  EXPECT_EQ(ok.value(), std::filesystem::canonical(dir / "a" / "cells.tif"));
  for (const char* bad : {"../secret.tif", "a/../../secret.tif", "/etc/passwd", "a/link.tif", ""}) {
    auto r = roots->resolve(bad);
    ASSERT_FALSE(r.ok()) << bad;
    EXPECT_EQ(r.error().code, core::ErrorCode::kPermissionDenied) << bad;
    EXPECT_EQ(r.error().message.find(outside.path().string()), std::string::npos);
  }
  EXPECT_EQ(roots->resolve("a/none.tif").error().code, core::ErrorCode::kNotFound);
  EXPECT_FALSE(DataRoots::create({dir / "missing"}).ok());
}

TEST(DataRoots, ListsFilesAndSeriesFolders) {
  test::TempDir dir;
  test::write_bytes(dir / "b.lsm", "x");
  test::write_bytes(dir / "a10.tif", "x");
  test::write_bytes(dir / "a9.tif", "x");
  test::write_bytes(dir / "notes.txt", "x");
  std::filesystem::create_directories(dir / "series");
  for (int t = 0; t < 3; ++t) test::write_bytes(dir / "series" / ("x_T" + std::to_string(t) + ".tif"), "x");
  std::filesystem::create_directories(dir / "cell.oif.files");
  test::write_bytes(dir / "cell.oif.files" / "s_C001.tif", "x");
  test::write_bytes(dir / "cell.oif", "x");
  auto roots = DataRoots::create({dir.path()});
  ASSERT_TRUE(roots.ok());
  std::vector<std::string> names;
  for (const auto& e : roots->list()) names.push_back(e.relative_path + (e.folder ? "/" : ""));
  EXPECT_EQ(names, (std::vector<std::string>{"a9.tif", "a10.tif", "b.lsm", "cell.oif", "series/"}));
  EXPECT_EQ(roots->list(2).size(), 2u);
}

}  // namespace
}  // namespace fluocast::io
