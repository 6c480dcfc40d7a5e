#include "session/session_store.hpp"

#include <unistd.h>

#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "session_test_support.hpp"

namespace fluocast::test {
namespace {

namespace fs = std::filesystem;

fs::path fresh_dir(const char* name) {
  auto dir = fs::temp_directory_path() / ("fluocast_store_" + std::to_string(::getpid()) + "_" + name);
  fs::remove_all(dir);
  return dir;
}

v1::SavedSession saved(const std::string& id, double distance) {
  v1::SavedSession s;
  s.set_session_id(id);
  s.set_owner_token("owner");
  s.set_controller_token("controller");
  s.set_viewer_token("viewer");
  s.mutable_scene()->set_dataset("demo");
  s.mutable_scene()->mutable_view()->mutable_camera()->set_distance(distance);
  return s;
}

TEST(SessionStore, SavesAtomicallyAndLoadsBack) {
  const auto dir = fresh_dir("roundtrip");
  auto store = session::SessionStore::open(dir);
  ASSERT_TRUE(store.ok()) << store.error().message;
  EXPECT_EQ(fs::status(dir).permissions() & fs::perms::all, fs::perms::owner_all);
  (*store)->save(saved("aa01", 1.0));
  (*store)->save(saved("aa01", 2.0));  // latest wins
  (*store)->save(saved("bb02", 3.0));
  (*store)->flush();
  auto loaded = (*store)->load_all();
  ASSERT_EQ(loaded.size(), 2u);
  EXPECT_EQ(loaded[0].session_id(), "aa01");
  EXPECT_EQ(loaded[0].scene().view().camera().distance(), 2.0);
  EXPECT_EQ(loaded[1].owner_token(), "owner");
  for (const auto& entry : fs::directory_iterator(dir)) EXPECT_NE(entry.path().extension(), ".tmp");
  fs::remove_all(dir);
}

TEST(SessionStore, TornAndForeignFilesAreSkippedNotFatal) {
  const auto dir = fresh_dir("torn");
  auto store = session::SessionStore::open(dir);
  ASSERT_TRUE(store.ok());
  ASSERT_TRUE((*store)->write_now(saved("cc03", 4.0)).ok());
  std::ofstream(dir / "dd04.session") << "\xff\xff\xff not protobuf";
  std::ofstream(dir / "ee05.session.tmp") << "leftover of a crash mid-write";
  auto other = saved("ff06", 5.0);
  std::string bytes;
  other.SerializeToString(&bytes);
  std::ofstream(dir / "0000.session") << bytes;  // id does not match the file name
  std::vector<std::string> skipped;
  auto loaded = (*store)->load_all(&skipped);
  ASSERT_EQ(loaded.size(), 1u);
  EXPECT_EQ(loaded[0].session_id(), "cc03");
  EXPECT_EQ(skipped.size(), 2u);
  // Ids that are not hex never become file names.
  EXPECT_FALSE((*store)->write_now(saved("../escape", 1.0)).ok());
  EXPECT_FALSE(session::is_valid_session_id("../x"));
  EXPECT_FALSE(session::is_valid_session_id(""));
  EXPECT_TRUE(session::is_valid_session_id("0123abcd"));
  fs::remove_all(dir);
}

TEST(SessionStore, RegistryRestoresSessionsWithTheirTokensAndScene) {
  const auto dir = fresh_dir("restore");
  std::string id, token;
  double distance = 0;
  {
    auto store = std::move(session::SessionStore::open(dir).value());
    auto options = quiet_options();
    options.save_delay = std::chrono::milliseconds(5);
    SessionHarness h(options);
    // Rebuild the registry with the store attached.
    const session::SessionDataset dataset = small_demo_dataset();
    session::RegistryOptions registry_options;
    registry_options.session = options;
    h.registry = std::make_unique<session::SessionRegistry>(
        h.io.get_executor(), session::SessionServices{&h.renderer, h.encoders.get(), "t", store.get()}, dataset,
        registry_options);
    TestClient c(*h.registry);
    c.send(hello_message(1, "", "", 32, 32));
    ASSERT_TRUE(h.pump_until([&] { return c.sink->count(v1::ServerMessage::kWelcome) == 1; }));
    id = c.sink->messages()[0].welcome().session_id();
    token = c.sink->messages()[0].welcome().token();
    c.send(camera_message(2, 0.5));
    h.pump_for(std::chrono::milliseconds(50));
    store->flush();
    EXPECT_GE(store->writes(), 1u);
    distance = 50.0;
  }
  auto store = std::move(session::SessionStore::open(dir).value());
  SessionHarness h;
  const session::SessionDataset dataset = small_demo_dataset();
  h.registry = std::make_unique<session::SessionRegistry>(
      h.io.get_executor(), session::SessionServices{&h.renderer, h.encoders.get(), "t", store.get()}, dataset,
      session::RegistryOptions{});
  EXPECT_EQ(h.registry->restore(), 1u);
  TestClient c(*h.registry);
  c.send(hello_message(1, id, token));
  ASSERT_TRUE(h.pump_until([&] { return c.sink->count(v1::ServerMessage::kWelcome) == 1; }));
  const auto& welcome = c.sink->messages()[0].welcome();
  EXPECT_EQ(welcome.role(), v1::ROLE_OWNER);
  EXPECT_EQ(welcome.scene().view().camera().distance(), distance);
  EXPECT_NEAR(welcome.scene().view().camera().orientation().y(), std::sin(0.25), 1e-9);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace fluocast::test
