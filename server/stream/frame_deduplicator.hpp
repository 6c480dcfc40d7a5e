#pragma once
// Duplicate-frame suppression: remembers the last payload sent and answers whether a new one has
// identical bytes (hash first, then an exact compare on a hash match, so there are no false hits).
#include <cstdint>
#include <memory>
#include <string>

namespace fluocast::stream {

class FrameDeduplicator {
 public:
  // True when `payload` equals the previous accepted payload; otherwise remembers it and returns false.
  bool is_duplicate(const std::shared_ptr<const std::string>& payload);
  void reset();

  static std::uint64_t hash_bytes(const std::string& bytes);

 private:
  std::shared_ptr<const std::string> last_;
  std::uint64_t last_hash_ = 0;
};

}  // namespace fluocast::stream
