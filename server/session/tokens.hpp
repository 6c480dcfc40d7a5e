#pragma once
// Session ids and join tokens: 128 random bits from the kernel (getrandom), hex encoded, and a
// constant-time comparison so a token cannot be guessed byte by byte from response timing.
#include <string>
#include <string_view>

#include "core/result.hpp"

namespace fluocast::session {

// 32 lowercase hex characters (128 bits). Fails only if the kernel's random source fails.
core::Result<std::string> random_token();

// Compares in time that depends only on the lengths, never on where the first difference is.
bool tokens_equal(std::string_view a, std::string_view b);

}  // namespace fluocast::session
