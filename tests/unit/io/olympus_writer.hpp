#pragma once
// Test fixture: Olympus FluoView files built at test time. OIF is a UTF-16 ini beside a
// "NAME.oif.files/" folder of one TIFF per plane; OIB packs the same files into an OLE2 compound
// file mapped by OibInfo.txt. Planes are named s_CcccZzzzTttt.tif, as FluoView writes them.
#include <cstdio>
#include <filesystem>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include <glm/vec3.hpp>

#include "ole_writer.hpp"
#include "tiff_writer.hpp"

namespace fluocast::io::test {

inline std::string utf16le(const std::string& ascii) {
  std::string out("\xff\xfe", 2);
  for (char c : ascii) {
    out += c == '\n' ? '\r' : c;
    out += '\0';
    if (c == '\n') out += std::string("\n\0", 2);
  }
  return out;
}

// The main settings: axes X, Y, C, Z (1000–3000 nm), T (500 ms), 0.3 µm pixels, 12 valid bits.
inline std::string oif_text(int channels, int z, int t, int x = 8, int y = 6) {
  std::string s;
  const char* codes[] = {"X", "Y", "C", "Z", "T"};
  const int sizes[] = {x, y, channels, z, t};
  for (int i = 0; i < 5; ++i) {
    s += "[Axis " + std::to_string(i) + " Parameters Common]\nAxisCode=\"" + codes[i] + "\"\nMaxSize=" + std::to_string(sizes[i]) + "\n";
    if (i == 3) s += "StartPosition=1000.0\nEndPosition=3000.0\nUnitName=\"nm\"\n";
    if (i == 4) s += "Interval=500\nUnitName=\"ms\"\n";
  }
  s += "[Reference Image Parameter]\nWidthConvertValue=0.3\nWidthUnit=\"um\"\nHeightConvertValue=0.3\nHeightUnit=\"um\"\nValidBitCounts=12\n";
  for (int c = 1; c <= channels; ++c) {
    s += "[Channel " + std::to_string(c) + " Parameters]\nCH Name=\"CH" + std::to_string(c) + "\"\nExcitationWavelength=" +
         (c == 1 ? "488" : "633") + "\nEmissionWavelength=" + (c == 1 ? "520" : "0") + "\n";
  }
  return utf16le(s);
}

// Value of pixel (x, y) of the plane of zero-based channel c, slice z, timepoint t.
using OlympusValue = std::function<int(int c, int z, int t, int x, int y)>;

inline std::string plane_name(int c, int z, int t) {
  char file[64];
  std::snprintf(file, sizeof file, "s_C%03dZ%03dT%03d.tif", c + 1, z + 1, t + 1);
  return file;
}

// One plane's TIFF: dims.x x dims.y pixels of plane (c, z, t).
inline void write_plane(const std::filesystem::path& path, glm::ivec3 dims, const OlympusValue& value, int c, int z, int t) {
  TiffSpec s;
  s.width = dims.x;
  s.height = dims.y;
  s.pages = 1;
  s.value = [=](int, int, int x, int y) { return value(c, z, t, x, y); };
  write_tiff(path, s);
}

inline void write_oif(const std::filesystem::path& oif, glm::ivec3 dims, int channels, int timepoints,
                      const OlympusValue& value) {
  write_bytes(oif, oif_text(channels, dims.z, timepoints, dims.x, dims.y));
  std::filesystem::path folder = oif;
  folder += ".files";
  std::filesystem::create_directories(folder);
  for (int c = 0; c < channels; ++c)
    for (int z = 0; z < dims.z; ++z)
      for (int t = 0; t < timepoints; ++t) write_plane(folder / plane_name(c, z, t), dims, value, c, z, t);
}

// An OIB's bytes; `scratch` is a folder for the plane TIFFs written on the way. `drop` names a
// plane (c, z, t) left out of the file, for the missing-plane error.
inline std::string make_oib(const std::filesystem::path& scratch, glm::ivec3 dims, int channels, int timepoints,
                            const OlympusValue& value, glm::ivec3 drop = {-1, -1, -1}) {
  std::vector<std::pair<std::string, std::string>> streams;
  std::string info = "[OibSaveInfo]\nVersion=2.0.0.0\nMainFileName=Stream00000\nStream00000=cell.oif\n"
                     "Storage00001=cell.oif.files\n";
  int n = 1;
  for (int c = 0; c < channels; ++c)
    for (int z = 0; z < dims.z; ++z)
      for (int t = 0; t < timepoints; ++t) {
        write_plane(scratch / "plane.tif", dims, value, c, z, t);
        char key[32];
        std::snprintf(key, sizeof key, "Stream%05d", n++);
        if (glm::ivec3(c, z, t) == drop) continue;
        info += std::string(key) + "=Storage00001/" + plane_name(c, z, t) + "\n";
        streams.emplace_back(std::string("Storage00001/") + key, read_bytes(scratch / "plane.tif"));
      }
  streams.emplace_back("OibInfo.txt", utf16le(info));
  streams.emplace_back("Stream00000", oif_text(channels, dims.z, timepoints, dims.x, dims.y));
  return write_ole(streams);
}

}  // namespace fluocast::io::test
