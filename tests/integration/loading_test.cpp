// Dataset loading as a long job (issue #7 point 3) over the wire: OpenDataset reports its read as
// JobProgress with a growing fraction, CancelJob stops it, the partial read is dropped and the
// dataset open before stays open and renders; a cancel for an unknown job is a clear error.
//
// The slow dataset is a Deflate TIFF whose pages all point at one compressed strip: a few kB on
// disk that decode to 1024 x 1024 x 256 voxels (256 MB), so the read takes a while on any machine
// while writing the file costs nothing.
#include <unistd.h>
#include <zlib.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "core/volume.hpp"
#include "io/tiff_writer.hpp"
#include "server_process.hpp"
#include "expect_join.hpp"
#include "ws_test_client.hpp"

namespace fluocast::test {
namespace {

namespace v1 = fluocast::v1;
namespace fs = std::filesystem;
using namespace std::chrono_literals;

constexpr int kSlowSide = 1024;
constexpr int kSlowDepth = 256;

void put16(std::string& out, std::uint16_t v) { out.append({static_cast<char>(v & 255), static_cast<char>(v >> 8)}); }
void put32(std::string& out, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) out.push_back(static_cast<char>((v >> (8 * i)) & 255));
}

// A little-endian 8-bit grey TIFF stack: `depth` pages, each one Deflate strip, all the same bytes.
void write_shared_strip_tiff(const fs::path& path, int side, int depth) {
  std::vector<unsigned char> plane(static_cast<std::size_t>(side) * side);
  std::uint32_t lcg = 12345;
  for (int y = 0; y < side; ++y) {
    for (int x = 0; x < side; ++x) {
      lcg = lcg * 1664525u + 1013904223u;
      // A smooth pattern with a little noise: real work for the decoder, not a run of zeros.
      plane[static_cast<std::size_t>(y) * side + x] = static_cast<unsigned char>(((x ^ y) & 0x3f) + ((lcg >> 28) & 7));
    }
  }
  uLongf packed_size = compressBound(static_cast<uLong>(plane.size()));
  std::vector<unsigned char> packed(packed_size);
  ASSERT_EQ(compress2(packed.data(), &packed_size, plane.data(), static_cast<uLong>(plane.size()), 6), Z_OK);
  packed.resize(packed_size);

  std::string file = "II";
  put16(file, 42);
  put32(file, 8 + static_cast<std::uint32_t>(packed.size()));  // first IFD right after the strip
  const std::uint32_t strip_at = 8;
  file.append(reinterpret_cast<const char*>(packed.data()), packed.size());
  constexpr std::uint16_t kEntries = 8;
  const std::uint32_t ifd_bytes = 2 + kEntries * 12 + 4;
  for (int z = 0; z < depth; ++z) {
    const auto ifd_at = static_cast<std::uint32_t>(file.size());
    put16(file, kEntries);
    const auto tag = [&](std::uint16_t id, std::uint16_t type, std::uint32_t value) {
      put16(file, id);
      put16(file, type);
      put32(file, 1);
      if (type == 3) {
        put16(file, static_cast<std::uint16_t>(value));
        put16(file, 0);
      } else {
        put32(file, value);
      }
    };
    tag(256, 4, static_cast<std::uint32_t>(side));  // ImageWidth
    tag(257, 4, static_cast<std::uint32_t>(side));  // ImageLength
    tag(258, 3, 8);                                 // BitsPerSample
    tag(259, 3, 8);                                 // Compression: Adobe Deflate
    tag(262, 3, 1);                                 // Photometric: min-is-black
    tag(273, 4, strip_at);                          // StripOffsets
    tag(278, 4, static_cast<std::uint32_t>(side));  // RowsPerStrip
    tag(279, 4, static_cast<std::uint32_t>(packed.size()));  // StripByteCounts
    put32(file, z + 1 < depth ? ifd_at + ifd_bytes : 0);
  }
  std::ofstream(path, std::ios::binary) << file;
}

core::Volume small_cube() {
  core::Volume v({24, 16, 8}, core::DataType::kU8, {1.0, 1.0, 1.0});
  auto data = v.as<std::uint8_t>();
  for (int z = 2; z < 6; ++z) {
    for (int y = 4; y < 12; ++y) {
      for (int x = 4; x < 20; ++x) data[v.index(x, y, z)] = 240;
    }
  }
  return v;
}

struct Joined : JoinedClient {
  std::uint64_t seq = 10;
  std::uint64_t next_seq() { return ++seq; }
};

// Receives (acking every frame) until `match` accepts a message or `timeout` passes.
std::optional<v1::ServerMessage> receive_acking(Joined& j, const std::function<bool(const v1::ServerMessage&)>& match,
                                                std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < deadline) {
    auto m = j.client->receive(std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now()));
    if (!m) break;
    if (m->has_frame()) j.client->send(make_frame_ack(j.next_seq(), m->frame()));
    if (match(*m)) return m;
  }
  return std::nullopt;
}

void send_open(Joined& j, const std::string& path) {
  v1::ClientMessage m;
  m.set_seq(j.next_seq());
  m.mutable_open_dataset()->set_path(path);
  ASSERT_TRUE(j.client->send(m));
}

void send_cancel(Joined& j, std::uint64_t job_id) {
  v1::ClientMessage m;
  m.set_seq(j.next_seq());
  m.mutable_cancel_job()->set_job_id(job_id);
  ASSERT_TRUE(j.client->send(m));
}

bool is_loading(const v1::ServerMessage& m) { return m.has_job_progress() && m.job_progress().kind() == "loading"; }

class Loading : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    root_ = fs::path(FLUOCAST_TEST_TMP) / ("loading-root-" + std::to_string(::getpid()));
    fs::remove_all(root_);
    fs::create_directories(root_);
    ASSERT_TRUE(io::write_tiff(root_ / "small.tif", small_cube()).ok());
    ASSERT_TRUE(io::write_tiff(root_ / "other.tif", small_cube()).ok());
    write_shared_strip_tiff(root_ / "slow.tif", kSlowSide, kSlowDepth);
    auto server = ServerProcess::start(FLUOCAST_BINARY, {"serve", "--data-root", root_.string(), "--dataset", "small.tif",
                                                         "--port", "0", "--bind", "127.0.0.1", "--no-adaptive",
                                                         "--still-delay-ms", "50"});
    ASSERT_TRUE(server.ok()) << server.error().message;
    server_ = std::move(*server).release();
  }
  static void TearDownTestSuite() {
    if (server_ != nullptr) {
      EXPECT_EQ(server_->stop(), 0);
    }
    delete server_;
    server_ = nullptr;
    fs::remove_all(root_);
  }
  void SetUp() override { ASSERT_NE(server_, nullptr); }
  Joined join_new() {
    Joined j;
    static_cast<JoinedClient&>(j) = expect_join(server_->port(), {"", "", 48, 32});
    EXPECT_TRUE(receive_acking(j, [](const v1::ServerMessage& m) { return m.has_frame(); }, 60s)) << "first frame";
    return j;
  }
  static inline ServerProcess* server_ = nullptr;
  static inline fs::path root_;
};

TEST_F(Loading, ProgressGrowsAndCancelKeepsTheOpenDataset) {
  Joined owner = join_new();
  ASSERT_EQ(owner.welcome.scene().dataset(), "small.tif");
  const std::uint64_t revision_before = owner.welcome.scene().revision();

  send_open(owner, "slow.tif");
  // Running reports until the fraction has grown twice; then cancel.
  std::vector<float> fractions;
  std::uint64_t job_id = 0;
  const std::uint64_t open_seq = owner.seq;
  auto grown = receive_acking(
      owner,
      [&](const v1::ServerMessage& m) {
        if (m.has_error()) return true;
        if (!is_loading(m)) return false;
        const auto& p = m.job_progress();
        if (p.state() != v1::JOB_STATE_RUNNING) return true;
        job_id = p.job_id();
        EXPECT_TRUE(p.cancellable());
        EXPECT_EQ(p.request_seq(), open_seq);
        EXPECT_EQ(p.title(), "Opening slow.tif");
        if (p.fraction() > 0.0f && (fractions.empty() || p.fraction() > fractions.back())) fractions.push_back(p.fraction());
        return fractions.size() >= 2;
      },
      60s);
  ASSERT_TRUE(grown) << "no loading progress";
  ASSERT_FALSE(grown->has_error()) << grown->error().message();
  ASSERT_EQ(grown->job_progress().state(), v1::JOB_STATE_RUNNING) << "the read ended before two reports";
  ASSERT_GE(fractions.size(), 2u);
  EXPECT_LT(fractions.front(), fractions.back());
  EXPECT_LT(fractions.back(), 1.0f);

  const auto cancel_sent = std::chrono::steady_clock::now();
  send_cancel(owner, job_id);
  std::vector<std::chrono::steady_clock::time_point> running_after_cancel;
  auto ended = receive_acking(
      owner,
      [&](const v1::ServerMessage& m) {
        if (m.has_error()) return true;
        if (!is_loading(m)) return false;
        if (m.job_progress().state() == v1::JOB_STATE_RUNNING) {
          running_after_cancel.push_back(std::chrono::steady_clock::now());
          return false;
        }
        return true;
      },
      30s);
  ASSERT_TRUE(ended) << "the cancelled load never ended";
  ASSERT_FALSE(ended->has_error()) << ended->error().message();
  EXPECT_EQ(ended->job_progress().job_id(), job_id);
  EXPECT_EQ(ended->job_progress().state(), v1::JOB_STATE_CANCELLED);
  EXPECT_FALSE(ended->job_progress().cancellable());
  EXPECT_GE(ended->job_progress().fraction(), fractions.back()) << "the bar stays where the read stopped";
  EXPECT_LE(ended->job_progress().fraction(), 1.0f);
  // The read stops at its next page, long before 256 pages would be decoded on a loaded machine.
  EXPECT_LT(std::chrono::steady_clock::now() - cancel_sent, 10s);
  // Reports queued before the cancel reached the session may still arrive (at most 10 a second);
  // once it has, none do.
  EXPECT_LE(running_after_cancel.size(), 3u) << "progress went on after the cancel";

  // Nothing changed: the old dataset still renders (a camera turn gives a new frame), and a
  // client joining now is welcomed with the scene from before.
  v1::ClientMessage turn = make_turned_camera(owner.next_seq(), owner.welcome.scene().view().camera(), 0.4);
  ASSERT_TRUE(owner.client->send(turn));
  auto frame = receive_acking(owner, [&](const auto& m) { return m.has_frame() && m.frame().input_seq() >= turn.seq(); }, 30s);
  ASSERT_TRUE(frame) << "no frame of the old dataset after the cancel";
  Joined second;
  static_cast<JoinedClient&>(second) = expect_join(server_->port(), {owner.welcome.session_id(), owner.welcome.token(), 48, 32});
  EXPECT_EQ(second.welcome.scene().dataset(), "small.tif");
  EXPECT_EQ(second.welcome.dataset().size_x(), 24u);
  EXPECT_GT(second.welcome.scene().revision(), revision_before) << "the camera turn is in the scene";

  // A later open works (the session is not stuck "opening").
  send_open(owner, "other.tif");
  auto switched = receive_acking(
      owner, [](const auto& m) { return m.has_error() || (m.has_scene_state() && m.scene_state().has_dataset()); }, 30s);
  ASSERT_TRUE(switched);
  ASSERT_FALSE(switched->has_error()) << switched->error().message();
  EXPECT_EQ(switched->scene_state().scene().dataset(), "other.tif");
}

TEST_F(Loading, CancelOfAnUnknownJobIsAClearError) {
  Joined owner = join_new();
  send_cancel(owner, 987654321);
  auto error = receive_acking(owner, [](const auto& m) { return m.has_error(); }, 20s);
  ASSERT_TRUE(error);
  EXPECT_EQ(error->error().code(), "not_found");
  EXPECT_EQ(error->error().message(), "no such job");
  EXPECT_EQ(error->error().request_seq(), owner.seq);
}

TEST_F(Loading, ViewersCannotCancelALoad) {
  Joined owner = join_new();
  const std::string links_path = "/api/sessions/" + owner.welcome.session_id() + "/links";
  auto links = http_get("127.0.0.1", server_->port(), links_path, {"Authorization: Bearer " + owner.welcome.token()});
  ASSERT_TRUE(links.ok());
  const auto token_at = links->body.find("&token=") + 7;
  Joined viewer;
  static_cast<JoinedClient&>(viewer) =
      expect_join(server_->port(), {owner.welcome.session_id(), links->body.substr(token_at, 32), 48, 32});
  ASSERT_EQ(viewer.welcome.role(), v1::ROLE_VIEWER);

  send_open(owner, "slow.tif");
  auto running = receive_acking(viewer, [](const auto& m) { return is_loading(m); }, 30s);
  ASSERT_TRUE(running) << "viewers see the load in their job list too";
  send_cancel(viewer, running->job_progress().job_id());
  auto denied = receive_acking(viewer, [](const auto& m) { return m.has_error(); }, 20s);
  ASSERT_TRUE(denied);
  EXPECT_EQ(denied->error().code(), "permission_denied");
  // The owner's cancel ends it (the suite's server must not stay busy reading).
  send_cancel(owner, running->job_progress().job_id());
  auto ended = receive_acking(owner, [](const auto& m) { return is_loading(m) && m.job_progress().state() != v1::JOB_STATE_RUNNING; }, 60s);
  ASSERT_TRUE(ended);
  EXPECT_TRUE(ended->job_progress().state() == v1::JOB_STATE_CANCELLED || ended->job_progress().state() == v1::JOB_STATE_DONE);
}

}  // namespace
}  // namespace fluocast::test
