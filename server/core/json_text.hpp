#pragma once
// JSON string literals for the few hand-written JSON outputs (`fluocast info`, the datasets
// listing, the HTTP API): quotes, backslashes and control characters escaped, everything else
// (UTF-8 included) passed through byte for byte.
#include <string>
#include <string_view>

namespace fluocast::core {

// `text` escaped for use between JSON double quotes.
std::string json_escape(std::string_view text);
// `text` as a complete JSON string literal, quotes included.
std::string json_quote(std::string_view text);

}  // namespace fluocast::core
