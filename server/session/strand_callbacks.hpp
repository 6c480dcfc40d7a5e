#pragma once
// Callbacks that other threads (render thread, encoder pool, timers) call back into a strand-owned
// object (a Session, an IndependentView) with: each runs on the object's strand and only while the
// object lives, so a closed session's late results are simply dropped.
#include <boost/asio/post.hpp>
#include <boost/asio/steady_timer.hpp>

#include <chrono>
#include <memory>
#include <utility>


namespace fluocast::session {

// Wraps `handler(Owner&, args...)` as a callable for any thread: it posts to `strand` (a copy of
// the owner's strand: copies serialize with it) and runs there if the owner still lives.
template <class Owner, class Strand, class Handler>
auto on_strand_while_alive(std::weak_ptr<Owner> owner, Strand strand, Handler handler) {
  return [owner = std::move(owner), strand = std::move(strand), handler = std::move(handler)](auto... args) {
    boost::asio::post(strand, [owner, handler, ... args = std::move(args)]() mutable {
      if (auto self = owner.lock()) handler(*self, std::move(args)...);
    });
  };
}

// Runs `handler(Owner&)` after `delay` unless the timer is cancelled or re-armed, or the owner died.
template <class Owner, class Handler>
void retry_after(boost::asio::steady_timer& timer, std::chrono::milliseconds delay, std::weak_ptr<Owner> owner,
                 Handler handler) {
  timer.expires_after(delay);
  timer.async_wait([owner = std::move(owner), handler = std::move(handler)](const boost::system::error_code& ec) {
    if (ec) return;
    if (auto self = owner.lock()) handler(*self);
  });
}

}  // namespace fluocast::session
