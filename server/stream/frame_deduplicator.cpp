#include "stream/frame_deduplicator.hpp"

#include <cstring>

namespace fluocast::stream {

std::uint64_t FrameDeduplicator::hash_bytes(const std::string& bytes) {
  // FNV-1a over 8-byte words, then the tail; fast enough for ~100 KB JPEGs and deterministic.
  std::uint64_t h = 0xcbf29ce484222325ull;
  constexpr std::uint64_t kPrime = 0x100000001b3ull;
  const char* p = bytes.data();
  std::size_t n = bytes.size();
  while (n >= 8) {
    std::uint64_t word;
    std::memcpy(&word, p, 8);
    h = (h ^ word) * kPrime;
    p += 8;
    n -= 8;
  }
  while (n > 0) {
    h = (h ^ static_cast<unsigned char>(*p)) * kPrime;
    ++p;
    --n;
  }
  return h ^ bytes.size();
}

bool FrameDeduplicator::is_duplicate(const std::shared_ptr<const std::string>& payload) {
  if (!payload) return false;
  const std::uint64_t h = hash_bytes(*payload);
  if (last_ && h == last_hash_ && *last_ == *payload) return true;
  last_ = payload;
  last_hash_ = h;
  return false;
}

void FrameDeduplicator::reset() {
  last_.reset();
  last_hash_ = 0;
}

}  // namespace fluocast::stream
