// Writes a tiny seed corpus for fuzz_open_file: one file per reader path (plain, tiled, RGB,
// ImageJ, OME-TIFF, NRRD raw/gzip headers). Usage: make_seeds DIR
#include <tiffio.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

namespace {
void write_seed_tiff(const std::filesystem::path& p, int samples, bool tiled, const char* description) {
  TIFF* t = TIFFOpen(p.c_str(), "w");
  for (int page = 0; page < 2; ++page) {
    TIFFSetField(t, TIFFTAG_IMAGEWIDTH, 16);
    TIFFSetField(t, TIFFTAG_IMAGELENGTH, 16);
    TIFFSetField(t, TIFFTAG_BITSPERSAMPLE, 8);
    TIFFSetField(t, TIFFTAG_SAMPLESPERPIXEL, samples);
    TIFFSetField(t, TIFFTAG_PHOTOMETRIC, samples == 3 ? PHOTOMETRIC_RGB : PHOTOMETRIC_MINISBLACK);
    TIFFSetField(t, TIFFTAG_COMPRESSION, COMPRESSION_LZW);
    if (description && page == 0) TIFFSetField(t, TIFFTAG_IMAGEDESCRIPTION, description);
    std::vector<std::uint8_t> pixels(16 * 16 * samples, static_cast<std::uint8_t>(page * 40 + 3));
    if (tiled) {
      TIFFSetField(t, TIFFTAG_TILEWIDTH, 16);
      TIFFSetField(t, TIFFTAG_TILELENGTH, 16);
      TIFFWriteEncodedTile(t, 0, pixels.data(), static_cast<tmsize_t>(pixels.size()));
    } else {
      TIFFSetField(t, TIFFTAG_ROWSPERSTRIP, 8);
      TIFFWriteEncodedStrip(t, 0, pixels.data(), static_cast<tmsize_t>(pixels.size() / 2));
      TIFFWriteEncodedStrip(t, 1, pixels.data(), static_cast<tmsize_t>(pixels.size() / 2));
    }
    TIFFWriteDirectory(t);
  }
  TIFFClose(t);
}
}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) return 2;
  const std::filesystem::path dir = argv[1];
  std::filesystem::create_directories(dir);
  write_seed_tiff(dir / "plain.tif", 1, false, nullptr);
  write_seed_tiff(dir / "tiled.tif", 1, true, nullptr);
  write_seed_tiff(dir / "rgb.tif", 3, false, nullptr);
  write_seed_tiff(dir / "imagej.tif", 1, false, "ImageJ=1.54f\nimages=2\nchannels=2\nslices=1\nunit=\\u00B5m\nspacing=0.5\n");
  write_seed_tiff(dir / "ome.tif", 1, false,
       "<OME><Image><Pixels DimensionOrder=\"XYZCT\" Type=\"uint8\" SizeX=\"16\" SizeY=\"16\" SizeZ=\"2\" "
       "SizeC=\"1\" SizeT=\"1\" PhysicalSizeX=\"0.2\"><Channel Name=\"a\" ExcitationWavelength=\"488\"/>"
       "<TiffData IFD=\"0\" PlaneCount=\"2\"/></Pixels></Image></OME>");
  std::ofstream(dir / "raw.nrrd", std::ios::binary)
      << "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 2 2 2\nspacings: 1 1 2\nencoding: raw\n\n" << std::string(8, '\x05');
  return 0;
}
