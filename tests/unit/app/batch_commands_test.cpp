// The batch commands end to end: the built fluocast binary on small generated TIFFs (written with
// io::write_tiff), its outputs read back with io::open_dataset / libtiff. Volumes stay tiny because
// llvmpipe is slow on the shared build machine.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <tiffio.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "core/volume.hpp"
#include "io/open_dataset.hpp"
#include "io/tiff_writer.hpp"

namespace fluocast {
namespace {

namespace fs = std::filesystem;

class ScratchDir {
 public:
  ScratchDir() {
    std::random_device rd;
    path_ = fs::path(FLUOCAST_TEST_TMP) / ("batch_" + std::to_string(rd()) + std::to_string(rd()));
    fs::create_directories(path_);
  }
  ~ScratchDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  const fs::path& path() const { return path_; }
  fs::path operator/(const std::string& name) const { return path_ / name; }

 private:
  fs::path path_;
};

struct CliRun {
  int exit_code = -1;
  std::string out;
  std::string err;
};

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string quoted(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

// Runs the binary with `args`, capturing stdout and stderr.
CliRun fluocast_cli(const ScratchDir& dir, const std::vector<std::string>& args) {
  std::string command = quoted(FLUOCAST_BINARY);
  for (const auto& a : args) command += " " + quoted(a);
  const fs::path out = dir / "stdout.txt", err = dir / "stderr.txt";
  command += " >" + quoted(out.string()) + " 2>" + quoted(err.string());
  const int status = std::system(command.c_str());
  CliRun r;
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.out = slurp(out);
  r.err = slurp(err);
  return r;
}

struct Blob {
  glm::dvec3 centre;
  double radius;
  std::uint8_t value;
};

constexpr glm::dvec3 kSpacing{0.5, 0.5, 2.0};

// u8 volume of solid spheres (in voxel units) on a faint, nonzero background.
core::Volume blobs_volume(glm::ivec3 dims, const std::vector<Blob>& blobs, std::uint8_t background = 3) {
  core::Volume v(dims, core::DataType::kU8, kSpacing);
  auto data = v.as<std::uint8_t>();
  for (int z = 0; z < dims.z; ++z)
    for (int y = 0; y < dims.y; ++y)
      for (int x = 0; x < dims.x; ++x) {
        std::uint8_t value = background;
        for (const auto& b : blobs) {
          const glm::dvec3 d = glm::dvec3(x, y, z) - b.centre;
          if (d.x * d.x + d.y * d.y + d.z * d.z <= b.radius * b.radius) value = b.value;
        }
        data[v.index(x, y, z)] = value;
      }
  return v;
}

bool inside(const Blob& b, int x, int y, int z) {
  const glm::dvec3 d = glm::dvec3(x, y, z) - b.centre;
  return d.x * d.x + d.y * d.y + d.z * d.z <= b.radius * b.radius;
}

void write_input(const fs::path& path, const core::Volume& v) {
  auto s = io::write_tiff(path, v);
  ASSERT_TRUE(s.ok()) << s.error().message;
}

// Reads a 32-bit label TIFF with libtiff (fluocast's reader takes 8/16-bit and float data only).
std::vector<std::uint32_t> read_labels(const fs::path& path, glm::ivec3 dims) {
  std::vector<std::uint32_t> labels(static_cast<std::size_t>(dims.x * dims.y * dims.z));
  std::unique_ptr<TIFF, void (*)(TIFF*)> tif(TIFFOpen(path.c_str(), "r"), TIFFClose);
  if (!tif) {
    ADD_FAILURE() << "cannot open " << path;
    return {};
  }
  int z = 0;
  do {
    std::uint32_t w = 0, h = 0;
    std::uint16_t bits = 0;
    TIFFGetField(tif.get(), TIFFTAG_IMAGEWIDTH, &w);
    TIFFGetField(tif.get(), TIFFTAG_IMAGELENGTH, &h);
    TIFFGetField(tif.get(), TIFFTAG_BITSPERSAMPLE, &bits);
    if (z >= dims.z || w != static_cast<std::uint32_t>(dims.x) || h != static_cast<std::uint32_t>(dims.y) || bits != 32) {
      ADD_FAILURE() << "unexpected page " << z << ": " << w << "x" << h << " " << bits << " bits";
      return {};
    }
    for (std::uint32_t y = 0; y < h; ++y) {
      TIFFReadScanline(tif.get(), labels.data() + (static_cast<std::size_t>(z) * h + y) * w, y);
    }
    ++z;
  } while (TIFFReadDirectory(tif.get()));
  EXPECT_EQ(z, dims.z);
  return labels;
}

std::vector<std::string> lines(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) {
    if (!line.empty()) out.push_back(line);
  }
  return out;
}

// ---- fluocast segment ----------------------------------------------------------------------

TEST(SegmentCommand, SeedSelectsItsBlobAndNotTheOther) {
  ScratchDir dir;
  const glm::ivec3 dims{40, 24, 12};
  const Blob a{{10, 12, 6}, 5.0, 200}, b{{29, 12, 6}, 5.0, 200};  // 9 dim voxels between them
  write_input(dir / "two.tif", blobs_volume(dims, {a, b}));
  const CliRun r = fluocast_cli(dir, {"segment", "--dataset", (dir / "two.tif").string(), "--channel", "0", "--seed",
                                   "10,12,6", "--threshold", "0.2", "--falloff", "0", "--out", (dir / "mask.tif").string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("selected"), std::string::npos) << r.out;

  auto mask = io::open_dataset((dir / "mask.tif").string());
  ASSERT_TRUE(mask.ok()) << mask.error().message;
  const core::DatasetInfo& info = mask.value()->info();
  EXPECT_EQ(info.dims, dims);
  EXPECT_EQ(info.type, core::DataType::kU8);
  EXPECT_EQ(info.voxel_size_um, kSpacing);
  auto tp = mask.value()->timepoint(0);
  ASSERT_TRUE(tp.ok());
  const core::Volume& m = *tp.value()->channels.at(0);
  std::size_t in_a = 0, selected_a = 0, selected_b = 0, selected_elsewhere = 0, other_values = 0;
  for (int z = 0; z < dims.z; ++z)
    for (int y = 0; y < dims.y; ++y)
      for (int x = 0; x < dims.x; ++x) {
        const auto v = m.as<std::uint8_t>()[m.index(x, y, z)];
        if (v != 0 && v != 255) ++other_values;
        const bool s = v == 255;
        if (inside(a, x, y, z)) {
          ++in_a;
          selected_a += s;
        } else if (inside(b, x, y, z)) {
          selected_b += s;
        } else {
          selected_elsewhere += s;
        }
      }
  EXPECT_EQ(other_values, 0u);
  EXPECT_EQ(selected_b, 0u);
  // IoU with blob A ≥ 0.9.
  EXPECT_GE(static_cast<double>(selected_a) / static_cast<double>(in_a + selected_elsewhere), 0.9)
      << selected_a << " of " << in_a << " selected, " << selected_elsewhere << " outside";
}

TEST(SegmentCommand, BadInputsGiveExitCodesAndMessages) {
  ScratchDir dir;
  write_input(dir / "small.tif", blobs_volume({16, 16, 4}, {{{8, 8, 2}, 3.0, 200}}));
  const std::string data = (dir / "small.tif").string(), out = (dir / "mask.tif").string();

  CliRun r = fluocast_cli(dir, {"segment", "--dataset", (dir / "missing.tif").string(), "--channel", "0", "--seed",
                             "1,1,1", "--out", out});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("fluocast segment: "), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("missing.tif"), std::string::npos) << r.err;

  r = fluocast_cli(dir, {"segment", "--dataset", data, "--channel", "0", "--seed", "1,1,1", "--bogus", "3", "--out", out});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("unknown option --bogus"), std::string::npos) << r.err;

  r = fluocast_cli(dir, {"segment", "--dataset", data, "--channel", "0", "--seed", "1,x,1", "--out", out});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("seed"), std::string::npos) << r.err;

  r = fluocast_cli(dir, {"segment", "--dataset", data, "--channel", "3", "--seed", "1,1,1", "--out", out});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("channel 3 does not exist"), std::string::npos) << r.err;

  r = fluocast_cli(dir, {"segment", "--dataset", data, "--channel", "0", "--seed", "99,1,1", "--out", out});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("seed"), std::string::npos) << r.err;

  r = fluocast_cli(dir, {"segment", "--dataset", data, "--channel", "0", "--seed", "8,8,2", "--out",
                         (dir / "nowhere" / "mask.tif").string()});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("folder does not exist"), std::string::npos) << r.err;

  EXPECT_FALSE(fs::exists(out));

  r = fluocast_cli(dir, {"segment"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--dataset is required"), std::string::npos) << r.err;
}

// ---- fluocast brainbow ---------------------------------------------------------------------

std::vector<Blob> four_blobs() {
  return {{{7, 7, 4}, 4.0, 220}, {{24, 7, 4}, 4.0, 160}, {{7, 24, 4}, 3.5, 250}, {{24, 24, 4}, 4.0, 120}};
}

void expect_one_label_per_blob(const std::vector<std::uint32_t>& labels, glm::ivec3 dims, const std::vector<Blob>& blobs) {
  ASSERT_EQ(labels.size(), static_cast<std::size_t>(dims.x * dims.y * dims.z));
  std::vector<std::set<std::uint32_t>> per_blob(blobs.size());
  std::set<std::uint32_t> all;
  std::size_t background_labelled = 0;
  for (int z = 0; z < dims.z; ++z)
    for (int y = 0; y < dims.y; ++y)
      for (int x = 0; x < dims.x; ++x) {
        const std::uint32_t id = labels[(static_cast<std::size_t>(z) * dims.y + y) * dims.x + x];
        bool in_blob = false;
        for (std::size_t i = 0; i < blobs.size(); ++i) {
          if (inside(blobs[i], x, y, z)) {
            per_blob[i].insert(id);
            in_blob = true;
          }
        }
        if (!in_blob && id != 0) ++background_labelled;
        if (id != 0) all.insert(id);
      }
  EXPECT_EQ(background_labelled, 0u);
  EXPECT_EQ(all.size(), blobs.size());
  for (std::size_t i = 0; i < blobs.size(); ++i) {
    ASSERT_EQ(per_blob[i].size(), 1u) << "blob " << i;
    EXPECT_NE(*per_blob[i].begin(), 0u);
  }
  // IDs are compact: 1..K.
  EXPECT_EQ(*all.begin(), 1u);
  EXPECT_EQ(*all.rbegin(), static_cast<std::uint32_t>(blobs.size()));
}

class BrainbowCommand : public ::testing::TestWithParam<bool> {};

TEST_P(BrainbowCommand, OneLabelPerBlobAndComponentTable) {
  const bool cpu = GetParam();
  ScratchDir dir;
  const glm::ivec3 dims{32, 32, 8};
  write_input(dir / "blobs.tif", blobs_volume(dims, four_blobs()));
  std::vector<std::string> args{"brainbow", "--dataset", (dir / "blobs.tif").string(), "--channel", "0", "--seed", "7",
                                "--components-csv", (dir / "components.csv").string(), "--out",
                                (dir / "labels.tif").string()};
  if (cpu) args.push_back("--cpu");
  const CliRun r = fluocast_cli(dir, args);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("4 components"), std::string::npos) << r.out;
  expect_one_label_per_blob(read_labels(dir / "labels.tif", dims), dims, four_blobs());

  const auto csv = lines(slurp(dir / "components.csv"));
  ASSERT_EQ(csv.size(), 5u);
  EXPECT_EQ(csv[0].rfind("id,voxels,volume_um3,", 0), 0u) << csv[0];
}

INSTANTIATE_TEST_SUITE_P(Engines, BrainbowCommand, ::testing::Values(true, false),
                         [](const auto& info) { return info.param ? std::string("Cpu") : std::string("Gpu"); });

TEST(BrainbowCommandErrors, BadInputs) {
  ScratchDir dir;
  write_input(dir / "blobs.tif", blobs_volume({16, 16, 4}, {{{8, 8, 2}, 3.0, 200}}));
  const std::string data = (dir / "blobs.tif").string();
  CliRun r = fluocast_cli(dir, {"brainbow", "--dataset", data, "--channel", "0", "--pass", "gradient:sigma=0.5",
                             "--out", (dir / "l.tif").string()});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("iterations"), std::string::npos) << r.err;
  r = fluocast_cli(dir, {"brainbow", "--dataset", data, "--channel", "0"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--out is required"), std::string::npos) << r.err;
  { std::ofstream(dir / "junk.tif") << "not a tiff at all"; }
  r = fluocast_cli(dir, {"brainbow", "--dataset", (dir / "junk.tif").string(), "--channel", "0", "--cpu", "--out",
                         (dir / "l.tif").string()});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("fluocast brainbow: "), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find(dir.path().string()), std::string::npos) << "no folders in messages: " << r.err;
  EXPECT_FALSE(fs::exists(dir / "l.tif"));
}

// ---- fluocast track ------------------------------------------------------------------------

TEST(TrackCommand, OneTrackPerMovingBlob) {
  ScratchDir dir;
  fs::create_directories(dir / "series");
  const glm::ivec3 dims{32, 32, 6};
  // Three blobs drifting 1-2 voxels per timepoint (they overlap their previous position).
  const std::vector<glm::dvec3> start{{7, 7, 3}, {23, 9, 3}, {12, 24, 3}};
  const std::vector<glm::dvec3> step{{1, 0, 0}, {0, 1.5, 0}, {1, -1, 0}};
  for (int t = 0; t < 3; ++t) {
    std::vector<Blob> blobs;
    for (std::size_t i = 0; i < start.size(); ++i) blobs.push_back({start[i] + step[i] * double(t), 3.5, 200});
    write_input(dir / "series" / ("cells_T" + std::to_string(t + 1) + ".tif"), blobs_volume(dims, blobs));
  }
  // The default preset (tracking_passes) keeps these solid blobs whole (Fig. 5.14's did not).
  const CliRun r = fluocast_cli(dir, {"track", "--dataset", (dir / "series").string(), "--channel", "0", "--cpu",
                                   "--events-csv", (dir / "events.csv").string(), "--out",
                                   (dir / "tracks.csv").string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("3 tracks over 3 timepoints"), std::string::npos) << r.out;

  const auto rows = lines(slurp(dir / "tracks.csv"));
  ASSERT_EQ(rows.size(), 1u + 9u);
  EXPECT_EQ(rows[0], "track_id,t,x_um,y_um,z_um,voxels");
  std::map<std::uint32_t, std::vector<std::pair<int, double>>> tracks;  // id -> (t, x_um)
  for (std::size_t i = 1; i < rows.size(); ++i) {
    std::istringstream in(rows[i]);
    std::string id, t, x;
    std::getline(in, id, ',');
    std::getline(in, t, ',');
    std::getline(in, x, ',');
    tracks[static_cast<std::uint32_t>(std::stoul(id))].push_back({std::stoi(t), std::stod(x)});
  }
  ASSERT_EQ(tracks.size(), 3u);
  std::set<long> starts;
  for (const auto& [id, points] : tracks) {
    ASSERT_EQ(points.size(), 3u) << "track " << id;
    std::set<int> ts;
    for (const auto& p : points) ts.insert(p.first);
    EXPECT_EQ(ts, (std::set<int>{0, 1, 2}));
    // The track follows one blob: its first centroid is one of the start positions (x in µm).
    for (const auto& p : points) {
      if (p.first == 0) starts.insert(std::lround((p.second / kSpacing.x) - 0.5));
    }
  }
  EXPECT_EQ(starts, (std::set<long>{7, 23, 12}));
  // No births, deaths, splits or merges after the first timepoint.
  const auto events = lines(slurp(dir / "events.csv"));
  ASSERT_FALSE(events.empty());
  EXPECT_EQ(events[0], "kind,t,track_id,other_track_id");
  for (std::size_t i = 1; i < events.size(); ++i) {
    std::istringstream in(events[i]);
    std::string kind, t;
    std::getline(in, kind, ',');
    std::getline(in, t, ',');
    EXPECT_EQ(t, "0") << events[i];
  }
}

TEST(TrackCommand, BadInputs) {
  ScratchDir dir;
  write_input(dir / "one.tif", blobs_volume({16, 16, 4}, {{{8, 8, 2}, 3.0, 200}}));
  CliRun r = fluocast_cli(dir, {"track", "--dataset", (dir / "one.tif").string(), "--channel", "0", "--first", "3",
                             "--last", "1", "--out", (dir / "t.csv").string()});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--last is before --first"), std::string::npos) << r.err;
  r = fluocast_cli(dir, {"track", "--dataset", (dir / "one.tif").string(), "--channel", "0", "--cpu", "--last", "4",
                         "--out", (dir / "t.csv").string()});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("timepoint range"), std::string::npos) << r.err;
  r = fluocast_cli(dir, {"track", "--dataset", (dir / "none").string(), "--channel", "0", "--cpu", "--out",
                         (dir / "t.csv").string()});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_FALSE(fs::exists(dir / "t.csv"));
}

// ---- help ----------------------------------------------------------------------------------

TEST(BatchHelp, EveryCommandListsItsOptionsWithDefaults) {
  ScratchDir dir;
  for (const char* command : {"segment", "brainbow", "track"}) {
    const CliRun r = fluocast_cli(dir, {command, "--help"});
    EXPECT_EQ(r.exit_code, 0) << command;
    EXPECT_NE(r.out.find(std::string("usage: fluocast ") + command), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("(default"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("--out"), std::string::npos) << r.out;
  }
  const CliRun top = fluocast_cli(dir, {"--help"});
  EXPECT_EQ(top.exit_code, 0);
  for (const char* command : {"segment", "brainbow", "track"}) {
    EXPECT_NE(top.out.find(std::string("  ") + command), std::string::npos) << top.out;
  }
}

}  // namespace
}  // namespace fluocast
