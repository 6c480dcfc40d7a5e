#include "core/json_text.hpp"

#include <string>

#include <gtest/gtest.h>

namespace fluocast::core {
namespace {

TEST(JsonText, EscapesQuotesBackslashesAndControlCharacters) {
  EXPECT_EQ(json_escape(R"(a "b" \c)"), R"(a \"b\" \\c)");
  EXPECT_EQ(json_escape("line\nnext\r\ttab"), R"(line\nnext\r\ttab)");
  EXPECT_EQ(json_escape(std::string("nul\0bell\x07", 9)), R"(nul\u0000bell\u0007)");
  EXPECT_EQ(json_escape("\x1f"), R"(\u001f)");
}

TEST(JsonText, PassesUtf8ThroughAndQuotes) {
  EXPECT_EQ(json_escape("5 \xC2\xB5m"), "5 \xC2\xB5m");  // "5 µm"
  EXPECT_EQ(json_quote("x"), "\"x\"");
  EXPECT_EQ(json_quote(""), "\"\"");
}

}  // namespace
}  // namespace fluocast::core
