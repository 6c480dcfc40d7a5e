#pragma once
// Test fixtures: writes small zarr v2 arrays and OME-Zarr groups with the same Debian codecs the
// reader decodes (blosc, zstd, zlib/gzip, raw), values from a function so tests can check every
// voxel. Test-only: the service never writes zarr.
#include <blosc.h>
#include <zstd.h>

#include <algorithm>
#include <array>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "deflate_bytes.hpp"
#include "tiff_writer.hpp"

namespace fluocast::io::test {

struct ZarrSpec {
  std::vector<std::int64_t> shape;   // C order, e.g. {t, c, z, y, x}
  std::vector<std::int64_t> chunks;
  std::string dtype = "<u2";         // <u2 >u2 |u1 <f4
  std::string compressor = "blosc";  // blosc zstd gzip zlib raw, or any id (written as is)
  std::string separator = ".";
  std::string fill_value = "0";
  // Chunks (by key) not written, so they read as fill_value.
  std::vector<std::string> skip_chunks;
  // Value at a multi-index (C order).
  std::function<double(const std::vector<std::int64_t>&)> value = [](const std::vector<std::int64_t>&) { return 0.0; };
};

inline std::string compress_chunk(const std::string& compressor, const std::string& raw, std::size_t item) {
  if (compressor == "raw") return raw;
  if (compressor == "blosc") {
    std::string out(raw.size() + BLOSC_MAX_OVERHEAD, '\0');
    const int n = blosc_compress_ctx(5, BLOSC_SHUFFLE, item, raw.size(), raw.data(), out.data(), out.size(), "lz4", 0, 1);
    out.resize(static_cast<std::size_t>(std::max(n, 0)));
    return out;
  }
  if (compressor == "zstd") {
    std::string out(ZSTD_compressBound(raw.size()), '\0');
    out.resize(ZSTD_compress(out.data(), out.size(), raw.data(), raw.size(), 3));
    return out;
  }
  return deflate_bytes(raw, compressor == "gzip" ? DeflateWrapper::kGzip : DeflateWrapper::kZlib);
}

inline std::string json_list(const std::vector<std::int64_t>& v) {
  std::string s = "[";
  for (std::size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + std::to_string(v[i]);
  return s + "]";
}

// Writes `dir`/.zarray and every chunk (edge chunks padded to full size, as zarr does).
inline void write_zarr_array(const std::filesystem::path& dir, const ZarrSpec& spec) {
  std::filesystem::create_directories(dir);
  const std::string compressor_json =
      spec.compressor == "raw"     ? "null"
      : spec.compressor == "blosc" ? R"({"id": "blosc", "cname": "lz4", "clevel": 5, "shuffle": 1, "blocksize": 0})"
                                   : "{\"id\": \"" + spec.compressor + "\", \"level\": 3}";
  write_bytes(dir / ".zarray", "{\"zarr_format\": 2, \"shape\": " + json_list(spec.shape) + ", \"chunks\": " +
                                   json_list(spec.chunks) + ", \"dtype\": \"" + spec.dtype + "\", \"compressor\": " +
                                   compressor_json + ", \"fill_value\": " + spec.fill_value +
                                   ", \"order\": \"C\", \"filters\": null, \"dimension_separator\": \"" + spec.separator +
                                   "\"}");
  const std::size_t n = spec.shape.size();
  const std::size_t item = spec.dtype[2] == '1' ? 1 : spec.dtype[2] == '2' ? 2 : 4;
  const bool big = spec.dtype[0] == '>';
  std::vector<std::int64_t> counts(n), chunk(n, 0), index(n);
  for (std::size_t a = 0; a < n; ++a) counts[a] = (spec.shape[a] + spec.chunks[a] - 1) / spec.chunks[a];
  while (true) {
    std::string key;
    for (std::size_t a = 0; a < n; ++a) key += (a ? spec.separator : "") + std::to_string(chunk[a]);
    std::int64_t elements = 1;
    for (auto c : spec.chunks) elements *= c;
    std::string raw(static_cast<std::size_t>(elements) * item, '\0');
    for (std::int64_t e = 0; e < elements; ++e) {
      std::int64_t rest = e;
      bool inside = true;
      for (std::size_t a = n; a-- > 0;) {
        index[a] = chunk[a] * spec.chunks[a] + rest % spec.chunks[a];
        rest /= spec.chunks[a];
        inside = inside && index[a] < spec.shape[a];
      }
      const double v = inside ? spec.value(index) : 0.0;
      unsigned char bytes[4];
      if (item == 1) {
        bytes[0] = static_cast<unsigned char>(v);
      } else if (item == 2) {
        const auto u = static_cast<std::uint16_t>(v);
        std::memcpy(bytes, &u, 2);
      } else {
        const auto f = static_cast<float>(v);
        std::memcpy(bytes, &f, 4);
      }
      if (big) std::reverse(bytes, bytes + item);
      std::memcpy(raw.data() + e * static_cast<std::int64_t>(item), bytes, item);
    }
    if (std::find(spec.skip_chunks.begin(), spec.skip_chunks.end(), key) == spec.skip_chunks.end()) {
      const std::filesystem::path file = dir / key;
      std::filesystem::create_directories(file.parent_path());
      write_bytes(file, compress_chunk(spec.compressor, raw, item));
    }
    std::size_t a = n;
    while (a-- > 0) {
      if (++chunk[a] < counts[a]) break;
      chunk[a] = 0;
    }
    if (a == static_cast<std::size_t>(-1)) break;
  }
}

// An OME-Zarr v0.4 image group: .zgroup, .zattrs (axes t,c,z,y,x in µm, one scale per level)
// and one array per level. Level l halves x and y (and z when `halve_z`).
inline void write_ome_zarr(const std::filesystem::path& dir, ZarrSpec base, int levels, std::array<double, 3> voxel_zyx,
                           bool halve_z = true, const std::string& extra_attrs = "") {
  std::filesystem::create_directories(dir);
  write_bytes(dir / ".zgroup", "{\"zarr_format\": 2}");
  std::string datasets;
  const auto value = base.value;
  for (int l = 0; l < levels; ++l) {
    ZarrSpec spec = base;
    const std::int64_t fz = halve_z ? (std::int64_t{1} << l) : 1, fxy = std::int64_t{1} << l;
    spec.shape[2] = std::max<std::int64_t>(1, base.shape[2] / fz);
    spec.shape[3] = std::max<std::int64_t>(1, base.shape[3] / fxy);
    spec.shape[4] = std::max<std::int64_t>(1, base.shape[4] / fxy);
    spec.value = [value, fz, fxy](const std::vector<std::int64_t>& i) {
      return value({i[0], i[1], i[2] * fz, i[3] * fxy, i[4] * fxy});
    };
    write_zarr_array(dir / std::to_string(l), spec);
    char scale[160];
    std::snprintf(scale, sizeof scale, "[1, 1, %g, %g, %g]", voxel_zyx[0] * static_cast<double>(fz),
                  voxel_zyx[1] * static_cast<double>(fxy), voxel_zyx[2] * static_cast<double>(fxy));
    datasets += std::string(l ? ", " : "") + "{\"path\": \"" + std::to_string(l) +
                "\", \"coordinateTransformations\": [{\"type\": \"scale\", \"scale\": " + scale + "}]}";
  }
  write_bytes(dir / ".zattrs",
              "{\"multiscales\": [{\"version\": \"0.4\", \"name\": \"cells\", \"axes\": ["
              "{\"name\": \"t\", \"type\": \"time\", \"unit\": \"second\"}, {\"name\": \"c\", \"type\": \"channel\"}, "
              "{\"name\": \"z\", \"type\": \"space\", \"unit\": \"micrometer\"}, "
              "{\"name\": \"y\", \"type\": \"space\", \"unit\": \"micrometer\"}, "
              "{\"name\": \"x\", \"type\": \"space\", \"unit\": \"micrometer\"}], \"datasets\": [" +
                  datasets + "]}]" + extra_attrs + "}");
}

}  // namespace fluocast::io::test
