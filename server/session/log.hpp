#pragma once
// Structured one-line logs on stderr: `ts=... level=info component=net msg="..." key=value ...`.
// Each line leaves in one write(2), so lines from different threads never interleave; no global
// logger object is needed.
#include <initializer_list>
#include <string_view>
#include <utility>

namespace fluocast::session {

enum class LogLevel { kDebug, kInfo, kWarning, kError };

using LogField = std::pair<std::string_view, std::string_view>;

void log(LogLevel level, std::string_view component, std::string_view message,
         std::initializer_list<LogField> fields = {});

}  // namespace fluocast::session
