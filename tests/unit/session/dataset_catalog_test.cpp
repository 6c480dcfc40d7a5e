// DatasetCatalog: listing under the data roots (with metadata, no internal paths, bounded),
// opening by root-relative path (bad paths refused with clear errors) and reads off the caller's
// thread. Fixtures are tiny TIFFs written at test time with io's writer.
#include "session/dataset_catalog.hpp"

#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <future>

#include <gtest/gtest.h>

#include "io/tiff_writer.hpp"

namespace fluocast::test {
namespace {

namespace fs = std::filesystem;

core::Volume ramp(glm::ivec3 dims, std::uint8_t base) {
  core::Volume v(dims, core::DataType::kU8, {0.5, 0.5, 2.0});
  auto data = v.as<std::uint8_t>();
  for (std::size_t i = 0; i < data.size(); ++i) data[i] = static_cast<std::uint8_t>(base + i % 7);
  return v;
}

class Catalog : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = fs::temp_directory_path() / ("fluocast-catalog-" + std::to_string(::getpid()) + "-" +
                                         ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(root_);
    fs::create_directories(root_ / "series");
    ASSERT_TRUE(io::write_tiff(root_ / "cells.tif", ramp({8, 6, 4}, 10)).ok());
    for (int t = 0; t < 3; ++t) {
      ASSERT_TRUE(io::write_tiff(root_ / "series" / ("s_T" + std::to_string(t) + ".tif"), ramp({8, 6, 4}, 40 * t)).ok());
    }
    std::ofstream(root_ / "broken.tif") << "II*\0 this is not really a tiff";
    std::ofstream(root_ / "notes.txt") << "not a dataset";
    ASSERT_TRUE(io::write_tiff(root_ / ".hidden.tif", ramp({4, 4, 2}, 1)).ok());
    session::CatalogOptions options;
    options.roots = {root_};
    options.store.cache_bytes = 1 << 20;
    auto catalog = session::DatasetCatalog::create(options);
    ASSERT_TRUE(catalog.ok()) << catalog.error().message;
    catalog_ = std::move(*catalog);
  }
  void TearDown() override {
    catalog_.reset();
    fs::remove_all(root_);
  }
  fs::path root_;
  std::unique_ptr<session::DatasetCatalog> catalog_;
};

TEST_F(Catalog, ListsDatasetsWithTheirMetadataAndNoInternalPaths) {
  const auto listing = catalog_->list();
  ASSERT_EQ(listing.entries.size(), 3u);  // broken.tif, cells.tif, series (natural order; hidden/txt skipped)
  EXPECT_FALSE(listing.truncated);
  const auto& broken = listing.entries[0];
  const auto& cells = listing.entries[1];
  const auto& series = listing.entries[2];
  EXPECT_EQ(broken.path, "broken.tif");
  EXPECT_FALSE(broken.info.has_value());
  EXPECT_FALSE(broken.error.empty());
  EXPECT_EQ(cells.path, "cells.tif");
  ASSERT_TRUE(cells.info.has_value()) << cells.error;
  EXPECT_EQ(cells.info->dims, glm::ivec3(8, 6, 4));
  EXPECT_EQ(cells.info->timepoint_count, 1);
  EXPECT_DOUBLE_EQ(cells.info->voxel_size_um.z, 2.0);
  EXPECT_EQ(series.path, "series");
  EXPECT_TRUE(series.folder);
  ASSERT_TRUE(series.info.has_value()) << series.error;
  EXPECT_EQ(series.info->timepoint_count, 3);

  const std::string json = session::listing_to_json(listing);
  EXPECT_EQ(json.find(root_.string()), std::string::npos) << json;
  EXPECT_EQ(json.find(".hidden"), std::string::npos);
  EXPECT_NE(json.find(R"({"path":"cells.tif","folder":false,"name":"cells.tif","format":)"), std::string::npos) << json;
  EXPECT_NE(json.find(R"("dims":{"x":8,"y":6,"z":4,"c":1,"t":1})"), std::string::npos) << json;
  EXPECT_NE(json.find(R"("dtype":"u8")"), std::string::npos) << json;
  EXPECT_NE(json.find(R"("voxel_size_um":{"x":0.5,"y":0.5,"z":2,"from_file":true})"), std::string::npos) << json;
  EXPECT_NE(json.find(R"({"path":"series","folder":true,)"), std::string::npos) << json;
  EXPECT_NE(json.find(R"("t":3)"), std::string::npos) << json;
  EXPECT_NE(json.find(R"({"path":"broken.tif","folder":false,"error":")"), std::string::npos) << json;
  EXPECT_NE(json.find(R"("truncated":false})"), std::string::npos) << json;

  fluocast::v1::DatasetList proto;
  session::listing_to_proto(listing, &proto);
  ASSERT_EQ(proto.entries_size(), 3);
  EXPECT_EQ(proto.entries(1).info().size_x(), 8u);
  EXPECT_EQ(proto.entries(2).info().timepoint_count(), 3u);
  EXPECT_FALSE(proto.entries(0).error().empty());
}

TEST_F(Catalog, ListingIsBoundedAndEscapesNames) {
  session::CatalogOptions options;
  options.roots = {root_};
  options.max_entries = 2;
  auto small = session::DatasetCatalog::create(options);
  ASSERT_TRUE(small.ok());
  const auto listing = (*small)->list();
  EXPECT_EQ(listing.entries.size(), 2u);
  EXPECT_TRUE(listing.truncated);
  EXPECT_NE(session::listing_to_json(listing).find(R"("truncated":true})"), std::string::npos);

  session::CatalogListing odd;
  odd.entries.push_back({"a\"b\\c\n.tif", false, std::nullopt, "bad \x01 byte"});
  EXPECT_EQ(session::listing_to_json(odd),
            "{\"datasets\":[{\"path\":\"a\\\"b\\\\c\\n.tif\",\"folder\":false,\"error\":\"bad \\u0001 byte\"}],"
            "\"truncated\":false}\n");
}

TEST_F(Catalog, OpensByRelativePathAndRefusesBadPaths) {
  auto series = catalog_->open("./series/");
  ASSERT_TRUE(series.ok()) << series.error().message;
  EXPECT_EQ(series->name, "series");
  ASSERT_TRUE(series->stored);
  EXPECT_EQ(series->dataset->info().timepoint_count, 3);
  ASSERT_TRUE(series->timepoint);
  EXPECT_EQ(series->timepoint->index, 0);
  // The same file opened twice is one copy in memory.
  auto again = catalog_->open("series");
  ASSERT_TRUE(again.ok());
  EXPECT_EQ(again->stored, series->stored);

  auto expect_refused = [&](const std::string& path, core::ErrorCode code) {
    auto opened = catalog_->open(path);
    ASSERT_FALSE(opened.ok()) << path;
    EXPECT_EQ(opened.error().code, code) << path << ": " << opened.error().message;
    EXPECT_EQ(opened.error().message.find(root_.string()), std::string::npos) << opened.error().message;
  };
  expect_refused("../etc/passwd", core::ErrorCode::kPermissionDenied);
  expect_refused("series/../../x.tif", core::ErrorCode::kPermissionDenied);
  expect_refused("/etc/passwd", core::ErrorCode::kPermissionDenied);
  expect_refused("missing.tif", core::ErrorCode::kNotFound);
  auto broken = catalog_->open("broken.tif");
  ASSERT_FALSE(broken.ok());
  EXPECT_NE(broken.error().message.find("broken.tif"), std::string::npos) << broken.error().message;
  EXPECT_EQ(broken.error().message.find(root_.string()), std::string::npos) << broken.error().message;
}

TEST_F(Catalog, AsyncFormsRunOffTheCallersThread) {
  std::promise<session::CatalogListing> listed;
  ASSERT_TRUE(catalog_->list_async([&](session::CatalogListing l) { listed.set_value(std::move(l)); }));
  auto listing = listed.get_future();
  ASSERT_EQ(listing.wait_for(std::chrono::seconds(20)), std::future_status::ready);
  EXPECT_EQ(listing.get().entries.size(), 3u);

  std::promise<core::Result<session::SessionDataset>> opened;
  ASSERT_TRUE(catalog_->open_async("series", [&](core::Result<session::SessionDataset> r) { opened.set_value(std::move(r)); }));
  auto dataset = opened.get_future().get();
  ASSERT_TRUE(dataset.ok()) << dataset.error().message;

  std::promise<core::Result<std::shared_ptr<const core::Timepoint>>> read;
  const auto caller = std::this_thread::get_id();
  std::thread::id reader;
  ASSERT_TRUE(catalog_->read_async(dataset->stored, 2, [&](auto r) {
    reader = std::this_thread::get_id();
    read.set_value(std::move(r));
  }));
  auto tp = read.get_future().get();
  ASSERT_TRUE(tp.ok()) << tp.error().message;
  EXPECT_EQ((*tp)->index, 2);
  EXPECT_NE(reader, caller);
  EXPECT_EQ((*tp)->channels[0]->as<std::uint8_t>()[0], 80);  // base 40 * t
  EXPECT_TRUE(dataset->stored->cached(2)) << "reads fill the shared cache";
}

}  // namespace
}  // namespace fluocast::test
