#include "net/static_files.hpp"

#include <unistd.h>

#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

namespace fluocast::net {
namespace {

namespace fs = std::filesystem;

class StaticFilesTest : public ::testing::Test {
 protected:
  void SetUp() override {
    base_ = fs::temp_directory_path() / ("fluocast_static_" + std::to_string(::getpid()) + "_" +
                                         ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(base_);
    root_ = base_ / "root";
    fs::create_directories(root_ / "assets");
    fs::create_directories(root_ / "docs");
    std::ofstream(root_ / "index.html") << "index";
    std::ofstream(root_ / "assets" / "app.js") << "js";
    std::ofstream(root_ / "docs" / "index.html") << "docs";
    std::ofstream(base_ / "secret.txt") << "secret";
    fs::create_directories(base_ / "outside");
    std::ofstream(base_ / "outside" / "x.js") << "x";
    fs::create_symlink(base_ / "secret.txt", root_ / "link.txt");
    fs::create_directory_symlink(base_ / "outside", root_ / "linkdir");
    fs::create_symlink(root_ / "assets" / "app.js", root_ / "alias.js");  // inside: fine
  }
  void TearDown() override { fs::remove_all(base_); }

  StaticFiles files() {
    auto f = StaticFiles::open(root_);
    EXPECT_TRUE(f.ok());
    return std::move(*f);
  }
  fs::path base_;
  fs::path root_;
};

TEST_F(StaticFilesTest, ResolvesFilesDirectoriesAndClientRoutes) {
  auto f = files();
  EXPECT_EQ(f.resolve("/")->filename(), "index.html");
  EXPECT_EQ(f.resolve("/assets/app.js")->filename(), "app.js");
  EXPECT_EQ(f.resolve("/assets/app.js?v=1#x")->filename(), "app.js");
  EXPECT_EQ(f.resolve("/assets//./app.js")->filename(), "app.js");
  EXPECT_EQ(f.resolve("/docs/")->parent_path().filename(), "docs");
  EXPECT_EQ(f.resolve("/%61ssets/app.js")->filename(), "app.js");  // %61 = 'a'
  EXPECT_EQ(*f.resolve("/session/abc"), fs::canonical(root_ / "index.html"));  // SPA route
  EXPECT_EQ(f.resolve("/alias.js")->filename(), "app.js");
  auto missing = f.resolve("/assets/missing.js");
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.error().code, core::ErrorCode::kNotFound);
}

TEST_F(StaticFilesTest, NothingOutsideTheRootIsEverServed) {
  auto f = files();
  for (const char* target : {"/../secret.txt", "/assets/../../secret.txt", "/%2e%2e/secret.txt", "/%2E%2E/secret.txt",
                             "/..%2fsecret.txt", "/assets/%2e%2e/%2e%2e/secret.txt", "/..\\secret.txt",
                             "/%5c..%5csecret.txt", "/link.txt", "/linkdir/x.js", "/index.html%00.js",
                             "/assets/app.js%0a"}) {
    auto r = f.resolve(target);
    ASSERT_FALSE(r.ok()) << target << " -> " << r->string();
    EXPECT_NE(r.error().code, core::ErrorCode::kNotFound) << target << ": must be refused, not looked up";
  }
  for (const char* target : {"", "secret.txt", "http://x/y", "/%zz", "/%4"}) {
    auto r = f.resolve(target);
    EXPECT_FALSE(r.ok()) << target;
  }
  // An absolute path after decoding is just a (missing) name inside the root.
  auto absolute = f.resolve("//" + (base_ / "secret.txt").string());
  if (absolute.ok()) {
    EXPECT_EQ(absolute->filename(), "index.html");  // SPA fallback at most
  }
}

TEST_F(StaticFilesTest, OpenRejectsMissingRoots) {
  EXPECT_FALSE(StaticFiles::open(base_ / "nope").ok());
  EXPECT_FALSE(StaticFiles::open(root_ / "index.html").ok());
}

TEST(MimeType, CommonWebTypes) {
  EXPECT_EQ(StaticFiles::mime_type("index.html"), "text/html; charset=utf-8");
  EXPECT_EQ(StaticFiles::mime_type("a.JS"), "text/javascript; charset=utf-8");
  EXPECT_EQ(StaticFiles::mime_type("a.css"), "text/css; charset=utf-8");
  EXPECT_EQ(StaticFiles::mime_type("a.svg"), "image/svg+xml");
  EXPECT_EQ(StaticFiles::mime_type("a.png"), "image/png");
  EXPECT_EQ(StaticFiles::mime_type("a.wasm"), "application/wasm");
  EXPECT_EQ(StaticFiles::mime_type("a.json"), "application/json");
  EXPECT_EQ(StaticFiles::mime_type("noext"), "application/octet-stream");
  EXPECT_EQ(StaticFiles::mime_type("dir.v1/noext"), "application/octet-stream");
}

TEST(PercentDecode, DecodesAndRejectsMalformedEscapes) {
  EXPECT_EQ(*percent_decode("/a%20b%2F"), "/a b/");
  EXPECT_FALSE(percent_decode("%").ok());
  EXPECT_FALSE(percent_decode("%2").ok());
  EXPECT_FALSE(percent_decode("%g0").ok());
}

}  // namespace
}  // namespace fluocast::net
