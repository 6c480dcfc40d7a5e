#pragma once
// Caps simultaneous connections per remote address. A connection holds an AddressSlot for its
// whole life (HTTP keep-alive and the WebSocket that upgrades from it share one slot).
#include <cstddef>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <unordered_map>

namespace fluocast::net {

class AddressLimiter : public std::enable_shared_from_this<AddressLimiter> {
 public:
  class Slot {
   public:
    Slot(std::shared_ptr<AddressLimiter> owner, std::string address)
        : owner_(std::move(owner)), address_(std::move(address)) {}
    ~Slot() { owner_->release(address_); }
    Slot(const Slot&) = delete;
    Slot& operator=(const Slot&) = delete;

   private:
    std::shared_ptr<AddressLimiter> owner_;
    std::string address_;
  };

  explicit AddressLimiter(std::size_t max_per_address) : max_per_address_(max_per_address) {}

  // A slot, or nothing when `address` already holds the maximum.
  std::unique_ptr<Slot> try_acquire(const std::string& address) {
    std::lock_guard lock(mutex_);
    auto& count = counts_[address];
    if (count >= max_per_address_) {
      if (count == 0) counts_.erase(address);
      return nullptr;
    }
    ++count;
    return std::make_unique<Slot>(shared_from_this(), address);
  }

  std::size_t connections(const std::string& address) const {
    std::lock_guard lock(mutex_);
    auto it = counts_.find(address);
    return it == counts_.end() ? 0 : it->second;
  }

 private:
  void release(const std::string& address) {
    std::lock_guard lock(mutex_);
    auto it = counts_.find(address);
    if (it != counts_.end() && --it->second == 0) counts_.erase(it);
  }

  const std::size_t max_per_address_;
  mutable std::mutex mutex_;
  std::unordered_map<std::string, std::size_t> counts_;
};

}  // namespace fluocast::net
