// `fluocast info`: JSON fields, text output, exit codes (0 ok, 1 bad input, 2 usage).
#include <gtest/gtest.h>

#include <sstream>
#include <string_view>
#include <vector>

#include "app/commands.hpp"
#include "tiff_writer.hpp"
#include "zarr_writer.hpp"

namespace fluocast::app {
namespace {

int run(std::vector<std::string_view> args, std::string& out, std::string& err) {
  std::ostringstream o, e;
  const int rc = run_info(args, o, e);
  out = o.str();
  err = e.str();
  return rc;
}

TEST(InfoCommand, JsonReportsEveryField) {
  io::test::TempDir dir;
  io::test::TiffSpec s;
  s.pages = 5;
  s.description = "ImageJ=1.54f\nimages=5\nslices=5\nunit=micron\nspacing=2\n";
  s.x_resolution = s.y_resolution = 2.0f;
  s.value = [](int, int, int x, int) { return x == 7 ? 1000 : 1; };
  io::test::write_tiff(dir / "stack.tif", s);
  const std::string path = (dir / "stack.tif").string();
  std::string out, err;
  ASSERT_EQ(run({path, "--json"}, out, err), 0) << err;
  for (const char* field : {"\"format\": \"imagej\"", "\"dims\": {\"x\": 8, \"y\": 6, \"z\": 5, \"c\": 1, \"t\": 1}",
                            "\"dtype\": \"u16\"", "\"significant_bits\": 10",
                            "\"voxel_size_um\": {\"x\": 0.5, \"y\": 0.5, \"z\": 2, \"from_file\": true}",
                            "\"name\": \"Channel 1\", \"excitation_nm\": null, \"emission_nm\": null, \"color\": \"#ffffff\"",
                            "\"timepoints\": 1", "\"bytes\": 480"}) {
    EXPECT_NE(out.find(field), std::string::npos) << "missing " << field << " in\n" << out;
  }
  EXPECT_NE(out.find("\"resolution_levels\": []"), std::string::npos) << out;
  ASSERT_EQ(run({path}, out, err), 0);
  EXPECT_NE(out.find("(from file)"), std::string::npos);
  EXPECT_EQ(out.find("levels in file"), std::string::npos) << out;
}

// A pyramidal OME-TIFF lists the reduced resolutions of its SubIFDs.
TEST(InfoCommand, PyramidalOmeTiffLevels) {
  io::test::TempDir dir;
  io::test::TiffSpec s;
  s.pages = 2;
  s.width = 16;
  s.height = 12;
  s.sub_ifd_levels = 2;
  s.description =
      "<?xml version=\"1.0\"?><OME xmlns=\"http://www.openmicroscopy.org/Schemas/OME/2016-06\"><Image ID=\"Image:0\">"
      "<Pixels ID=\"Pixels:0\" DimensionOrder=\"XYZCT\" Type=\"uint16\" SizeX=\"16\" SizeY=\"12\" SizeZ=\"2\" "
      "SizeC=\"1\" SizeT=\"1\"><Channel ID=\"Channel:0:0\" SamplesPerPixel=\"1\"/><TiffData/></Pixels></Image></OME>";
  io::test::write_tiff(dir / "pyramid.ome.tif", s);
  std::string out, err;
  ASSERT_EQ(run({(dir / "pyramid.ome.tif").string(), "--json"}, out, err), 0) << err;
  EXPECT_NE(out.find("\"format\": \"ome-tiff\""), std::string::npos) << out;
  EXPECT_NE(out.find("\"resolution_levels\": [{\"x\": 8, \"y\": 6, \"z\": 2}, {\"x\": 4, \"y\": 3, \"z\": 2}]"),
            std::string::npos)
      << out;
}

TEST(InfoCommand, ExitCodes) {
  io::test::TempDir dir;
  io::test::write_bytes(dir / "junk.tif", "II*\0garbage");
  std::string out, err;
  EXPECT_EQ(run({(dir / "junk.tif").string()}, out, err), 1);
  EXPECT_NE(err.find("junk.tif"), std::string::npos);
  EXPECT_EQ(err.find(dir.path().string()), std::string::npos) << err;
  EXPECT_EQ(run({}, out, err), 2);
  EXPECT_EQ(run({"a", "b"}, out, err), 2);
  EXPECT_EQ(run({"a", "--bogus"}, out, err), 2);
  EXPECT_EQ(run({"a", "--max-volume-mb", "x"}, out, err), 2);
  EXPECT_EQ(run({(dir / "nothing").string()}, out, err), 1);
}

TEST(InfoCommand, OmeZarrFolder) {
  io::test::TempDir dir;
  io::test::ZarrSpec spec;
  spec.shape = {3, 2, 4, 6, 8};  // t, c, z, y, x
  spec.chunks = {1, 1, 4, 3, 3};
  spec.compressor = "zstd";
  spec.value = [](const std::vector<std::int64_t>& i) { return static_cast<double>(i[4] == 7 ? 3000 : 1); };
  io::test::write_ome_zarr(dir / "cells.ome.zarr", spec, 2, {2.0, 0.5, 0.5}, true,
                           R"(, "omero": {"channels": [{"label": "nuclei", "color": "0000FF"}, {"label": "membrane"}]})");
  std::string out, err;
  ASSERT_EQ(run({(dir / "cells.ome.zarr").string(), "--json"}, out, err), 0) << err;
  for (const char* field : {"\"format\": \"ome-zarr\"", "\"dims\": {\"x\": 8, \"y\": 6, \"z\": 4, \"c\": 2, \"t\": 3}",
                            "\"dtype\": \"u16\"", "\"significant_bits\": 12",
                            "\"voxel_size_um\": {\"x\": 0.5, \"y\": 0.5, \"z\": 2, \"from_file\": true}",
                            "\"name\": \"nuclei\"", "\"color\": \"#0000ff\"", "\"timepoints\": 3",
                            "\"resolution_levels\": [{\"x\": 4, \"y\": 3, \"z\": 2}]"}) {
    EXPECT_NE(out.find(field), std::string::npos) << "missing " << field << " in\n" << out;
  }
  ASSERT_EQ(run({(dir / "cells.ome.zarr").string()}, out, err), 0) << err;
  EXPECT_NE(out.find("levels in file:   4 x 3 x 2\n"), std::string::npos) << out;
  // A broken chunk of timepoint 0 fails the command with a message naming the chunk, not the folder.
  io::test::write_bytes(dir / "cells.ome.zarr" / "0" / "0.0.0.0.0", "garbage");
  EXPECT_EQ(run({(dir / "cells.ome.zarr").string()}, out, err), 1);
  EXPECT_NE(err.find("chunk 0.0.0.0.0"), std::string::npos) << err;
  EXPECT_EQ(err.find(dir.path().string()), std::string::npos) << err;
}

}  // namespace
}  // namespace fluocast::app
