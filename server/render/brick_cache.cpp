#include "render/brick_cache.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <string>

#include "core/value_range_grid.hpp"
#include "render/volume_texture_cache.hpp"

namespace fluocast::render {

namespace {

struct TextureFormat {
  GLenum internal_format;
  GLenum format;
  GLenum type;
};

TextureFormat format_of(core::DataType type) {
  switch (type) {
    case core::DataType::kU8: return {GL_R8, GL_RED, GL_UNSIGNED_BYTE};
    case core::DataType::kU16: return {GL_R16, GL_RED, GL_UNSIGNED_SHORT};
    case core::DataType::kF32: return {GL_R32F, GL_RED, GL_FLOAT};
  }
  return {GL_R8, GL_RED, GL_UNSIGNED_BYTE};
}

}  // namespace

void BrickCache::erase_host(HostMap::iterator it) {
  stats_.host_bytes -= it->second.held;
  host_lru_.erase(it->second.recency);
  host_entries_.erase(it);
}

core::Result<std::shared_ptr<const std::vector<std::byte>>> BrickCache::host_brick(
    const std::shared_ptr<const core::Volume>& owner, const Brick& brick, const Key& key, float* read_range,
    std::shared_ptr<const BrickCells>& cells) {
  const core::Volume& volume = *owner;
  if (auto it = host_entries_.find(key); it != host_entries_.end()) {
    if (!it->second.owner.expired()) {
      host_lru_.splice(host_lru_.begin(), host_lru_, it->second.recency);
      cells = it->second.cells;
      return it->second.bytes;
    }
    erase_host(it);  // a dead volume's brick at a reused address
  }
  const std::size_t bytes = host_bytes_of(volume, brick.tex_lo, brick.tex_size());
  const std::size_t box_bytes = brick.tex_voxels() * core::bytes_per_voxel(volume.type());
  // Room first, so the host never holds more than the budget plus the brick being read.
  while (!host_lru_.empty() && stats_.host_bytes + bytes > host_budget_bytes_) erase_host(host_entries_.find(host_lru_.back()));
  auto data = std::make_shared<std::vector<std::byte>>(box_bytes);
  stats_.host_peak_bytes = std::max(stats_.host_peak_bytes, stats_.host_bytes + bytes);
  ++stats_.host_reads;
  if (auto s = volume.read_box(brick.tex_lo, brick.tex_size(), *data); !s) {
    ++stats_.host_read_errors;
    return core::make_error(s.error().code, "reading a brick of a channel streamed from disk failed: " + s.error().message);
  }
  if (volume.type() == core::DataType::kF32) {
    // The GPU sees non-finite values mapped, as for in-memory volumes.
    const float top = static_cast<float>(std::max(volume.max_value(), 0.0));
    float* values = reinterpret_cast<float*>(data->data());
    for (std::size_t i = 0; i < brick.tex_voxels(); ++i) values[i] = finite_voxel(values[i], top);
  }
  if (read_range != nullptr) {
    const auto range = box_value_range(*data, volume.type());
    read_range[0] = range[0];
    read_range[1] = range[1];
  }
  // Without a loader the reads are on this thread anyway.
  if (const int cell_size = exact_cell_size(volume); cell_size > 0) {
    cells = std::make_shared<const BrickCells>(exact_brick_cells(volume, cell_size, brick.tex_lo, brick.tex_size(), *data));
  }
  std::shared_ptr<const std::vector<std::byte>> shared = std::move(data);
  if (stats_.host_bytes + bytes <= host_budget_bytes_) {
    host_lru_.push_front(key);
    HostEntry entry{owner, shared, host_lru_.begin()};
    entry.held = bytes;
    entry.cells = cells;
    host_entries_.emplace(key, std::move(entry));
    stats_.host_bytes += bytes;
  }
  return shared;
}

int BrickCache::exact_cell_size(const core::Volume& volume) const {
  if (!exact_cells_ || !volume.is_streamed() || core::surveyed_source(volume) == nullptr) return 0;
  return streamed_cell_size(volume.dims());
}

std::size_t BrickCache::host_bytes_of(const core::Volume& volume, glm::ivec3 origin, glm::ivec3 size) const {
  const std::size_t box = static_cast<std::size_t>(size.x) * size.y * size.z * core::bytes_per_voxel(volume.type());
  return box + exact_brick_cells_bytes(volume.dims(), exact_cell_size(volume), origin, size);
}

void BrickCache::set_loader_threads(int threads, std::size_t max_queued) {
  if (loader_) {
    drop_queued(false);
    while (!flights_.empty()) {
      loader_->wait(results_);
      file_results();
    }
  }
  loader_.reset();
  if (threads > 0) loader_ = std::make_unique<BrickLoader>(threads, max_queued);
}

void BrickCache::file_results(const Key* waiting, core::Status* waiting_status) {
  loader_->collect(results_);  // after what wait() may have put there
  for (BrickLoadResult& result : results_) {
    auto ticket = ticket_keys_.find(result.ticket);
    if (ticket == ticket_keys_.end()) continue;  // cannot happen: every request is filed
    const Key key = ticket->second;
    ticket_keys_.erase(ticket);
    auto flight = flights_.find(key);
    const Flight done = flight->second;
    flights_.erase(flight);
    release(done.bytes);
    if (result.dropped) {
      ++stats_.loader_drops;
      continue;
    }
    ++stats_.host_reads;
    if (!result.status) {
      ++stats_.host_read_errors;
      if (waiting != nullptr && *waiting == key && waiting_status != nullptr) *waiting_status = result.status;
      continue;  // a later acquire reads it again (and reports the error if it is needed)
    }
    if (done.owner.expired()) {
      ++stats_.loader_drops;
      continue;
    }
    if (auto old = host_entries_.find(key); old != host_entries_.end()) erase_host(old);
    host_lru_.push_front(key);
    HostEntry entry{done.owner, std::move(result.data), host_lru_.begin()};
    entry.held = done.bytes;
    entry.cells = std::move(result.cells);
    entry.range[0] = result.range[0];
    entry.range[1] = result.range[1];
    entry.prefetched = true;
    entry.protect_plan = done.protect_plan;
    stats_.host_bytes += done.bytes;
    host_entries_.emplace(key, std::move(entry));
  }
  results_.clear();
}

bool BrickCache::reserve(std::size_t bytes, bool urgent, bool may_evict) {
  const auto fits = [&] { return stats_.host_bytes + stats_.host_in_flight_bytes + bytes <= host_budget_bytes_; };
  const auto evict = [&](bool protected_too) {
    // Oldest first; `it` is the node after the candidate, so erasing keeps it valid.
    auto it = host_lru_.end();
    while (!fits() && it != host_lru_.begin()) {
      const auto candidate = std::prev(it);
      auto entry = host_entries_.find(*candidate);
      if (!protected_too && entry->second.protect_plan == plan_id_ && !entry->second.owner.expired()) {
        it = candidate;
        continue;
      }
      erase_host(entry);
    }
  };
  if (may_evict) evict(false);
  if (!fits() && urgent) {
    evict(true);
    if (!fits() && !flights_.empty()) {
      // The reads ahead hold the rest: the brick needed now goes first, so they are cancelled
      // (queued) or filed and evicted (running).
      drop_queued(true);
      while (!flights_.empty()) {
        loader_->wait(results_);
        file_results();
      }
      evict(true);
    }
  }
  if (!fits() && !urgent) return false;
  stats_.host_in_flight_bytes += bytes;  // urgent and still over: the budget is below one brick
  note_host_peak();
  return true;
}

bool BrickCache::submit_read(const std::shared_ptr<const core::Volume>& volume, const Key& key, glm::ivec3 origin,
                             glm::ivec3 size, std::size_t bytes, bool urgent) {
  BrickLoadRequest request;
  request.ticket = next_ticket_++;
  request.volume = volume;
  request.origin = origin;
  request.size = size;
  // `bytes` (reserved) holds the box and its cells.
  request.cell_size = exact_cell_size(*volume);
  request.bytes = static_cast<std::size_t>(size.x) * size.y * size.z * core::bytes_per_voxel(volume->type());
  request.cell_bytes = bytes - request.bytes;
  cancelled_.clear();
  if (!loader_->submit(request, urgent, &cancelled_)) return false;
  for (const BrickLoadRequest& displaced : cancelled_) {  // urgent into a full queue: the farthest waits no more
    auto key_of = ticket_keys_.find(displaced.ticket);
    release(displaced.bytes + displaced.cell_bytes);
    flights_.erase(key_of->second);
    ticket_keys_.erase(key_of);
    ++stats_.loader_drops;
  }
  cancelled_.clear();
  Flight flight;
  flight.ticket = request.ticket;
  flight.bytes = bytes;
  flight.owner = volume;
  flight.protect_plan = plan_kind_ == PlanKind::kDraw ? plan_id_ : 0;
  flight.in_plan = plan_id_;
  flights_[key] = flight;
  ticket_keys_[request.ticket] = key;
  ++stats_.loader_requests;
  return true;
}

void BrickCache::drop_queued(bool count_stale) {
  cancelled_.clear();
  loader_->cancel_queued(cancelled_);
  for (const BrickLoadRequest& request : cancelled_) {
    auto key_of = ticket_keys_.find(request.ticket);
    auto flight = flights_.find(key_of->second);
    // A request the new plan lists again is queued again in its new place: not dropped, and
    // counted as one request.
    if (count_stale && flight->second.in_plan != plan_id_) {
      ++stats_.loader_drops;
    } else if (count_stale) {
      --stats_.loader_requests;
    }
    release(request.bytes + request.cell_bytes);
    flights_.erase(flight);
    ticket_keys_.erase(key_of);
  }
  cancelled_.clear();
}

void BrickCache::plan_begin(PlanKind kind) {
  if (!loader_) return;
  plan_.clear();
  plan_next_ = 0;
  plan_kind_ = kind;
  ++plan_id_;
}

void BrickCache::plan_add(const std::shared_ptr<const core::Volume>& volume, const BrickLayout& layout, int brick) {
  if (!loader_ || !volume->is_streamed()) return;
  const Key key{volume.get(), layout.core_size, brick};
  if (auto gpu = entries_.find(key); gpu != entries_.end() && !gpu->second.owner.expired()) return;  // no read needed
  const Brick& b = layout.bricks.at(static_cast<std::size_t>(brick));
  PlanItem item;
  item.volume = volume;
  item.key = key;
  item.origin = b.tex_lo;
  item.size = b.tex_size();
  item.bytes = host_bytes_of(*volume, b.tex_lo, b.tex_size());
  plan_.push_back(std::move(item));
}

void BrickCache::plan_end() {
  if (!loader_) return;
  file_results();
  // What this plan lists and the host or the loader already has: kept for it (a draw protects
  // its host bricks from the reads ahead until they are drawn).
  for (const PlanItem& item : plan_) {
    if (auto host = host_entries_.find(item.key); host != host_entries_.end()) {
      if (plan_kind_ == PlanKind::kDraw) host->second.protect_plan = plan_id_;
    } else if (auto flight = flights_.find(item.key); flight != flights_.end()) {
      flight->second.in_plan = plan_id_;
      if (plan_kind_ == PlanKind::kDraw) flight->second.protect_plan = plan_id_;
    }
  }
  // Queued requests go back in this plan's order (the stale ones are dropped).
  drop_queued(true);
  issue_ahead();
}

void BrickCache::issue_ahead() {
  while (plan_next_ < plan_.size() && loader_->queued() < loader_->max_queued()) {
    const PlanItem& item = plan_[plan_next_];
    auto volume = item.volume.lock();
    if (!volume) {
      ++plan_next_;
      continue;
    }
    if (auto host = host_entries_.find(item.key); host != host_entries_.end() && !host->second.owner.expired()) {
      ++plan_next_;
      continue;
    }
    if (flights_.contains(item.key)) {
      ++plan_next_;
      continue;
    }
    // Nearest first: a read that does not fit yet waits for the bricks before it to be drawn.
    if (!reserve(item.bytes, false, plan_kind_ != PlanKind::kAround)) break;
    if (!submit_read(volume, item.key, item.origin, item.size, item.bytes, false)) {
      release(item.bytes);
      break;
    }
    ++plan_next_;
  }
}

core::Result<std::shared_ptr<const std::vector<std::byte>>> BrickCache::loaded_brick(
    const std::shared_ptr<const core::Volume>& owner, const Brick& brick, const Key& key, float* read_range,
    std::shared_ptr<const BrickCells>& cells) {
  file_results();
  bool waited = false;
  for (;;) {
    if (auto it = host_entries_.find(key); it != host_entries_.end()) {
      if (!it->second.owner.expired()) {
        HostEntry& entry = it->second;
        host_lru_.splice(host_lru_.begin(), host_lru_, entry.recency);
        if (entry.prefetched && !waited) ++stats_.loader_prefetch_hits;
        entry.prefetched = false;
        entry.protect_plan = 0;  // acquired: an ordinary LRU entry again
        if (read_range != nullptr) {
          read_range[0] = entry.range[0];
          read_range[1] = entry.range[1];
        }
        cells = entry.cells;
        auto bytes = entry.bytes;
        issue_ahead();  // its turn is over: the window moves on
        return bytes;
      }
      erase_host(it);  // a dead volume's brick at a reused address
    }
    if (!flights_.contains(key)) {
      // Needed now and not requested yet (not planned, or the budget held it back).
      const std::size_t bytes = host_bytes_of(*owner, brick.tex_lo, brick.tex_size());
      reserve(bytes, true);
      if (!submit_read(owner, key, brick.tex_lo, brick.tex_size(), bytes, true)) {
        release(bytes);  // cannot happen: an urgent request always fits
        return core::make_error(core::ErrorCode::kInternal, "the brick loader refused a read");
      }
    }
    const auto start = std::chrono::steady_clock::now();
    core::Status failed;
    while (flights_.contains(key) && failed) {
      loader_->wait(results_);
      file_results(&key, &failed);
    }
    stats_.loader_wait_us += static_cast<std::uint64_t>(
        std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::steady_clock::now() - start).count());
    ++stats_.loader_waits;
    waited = true;
    if (!failed) {
      return core::make_error(failed.error().code, "reading a brick of a channel streamed from disk failed: " +
                                                       failed.error().message);
    }
  }
}

core::Result<gpu::Texture> BrickCache::upload(const std::shared_ptr<const core::Volume>& owner, const Brick& brick,
                                              const Key& key, float* read_range,
                                              std::shared_ptr<const BrickCells>* uploaded_cells) {
  const core::Volume& volume = *owner;
  const glm::ivec3 size = brick.tex_size();
  const glm::ivec3 dims = volume.dims();
  const TextureFormat fmt = format_of(volume.type());
  if (volume.is_streamed()) {
    // Read (or reuse) the brick's box on the host, then upload it densely.
    std::shared_ptr<const BrickCells> cells;
    auto host = loader_ ? loaded_brick(owner, brick, key, read_range, cells)
                        : host_brick(owner, brick, key, read_range, cells);
    if (!host) return host.error();
    bool over_budget = false;
    auto texture = take_texture(fmt.internal_format, size, host.value()->size(), over_budget);
    if (over_budget) ++stats_.over_budget;
    glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
    glTextureSubImage3D(texture.id(), 0, 0, 0, 0, size.x, size.y, size.z, fmt.format, fmt.type, host.value()->data());
    if (auto s = check_upload("a brick"); !s) return s.error();
    if (uploaded_cells != nullptr && cells) *uploaded_cells = std::move(cells);
    return texture;
  }
  bool over_budget = false;
  auto texture = take_texture(fmt.internal_format, size, brick.tex_voxels() * core::bytes_per_voxel(volume.type()), over_budget);
  if (over_budget) ++stats_.over_budget;
  glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
  if (volume.type() == core::DataType::kF32) {
    // Same NaN/Inf mapping as the whole-volume upload, so filtering never spreads them.
    const auto values = volume.as<const float>();
    const float top = static_cast<float>(std::max(volume.max_value(), 0.0));
    float_scratch_.resize(brick.tex_voxels());
    std::size_t i = 0;
    for (int z = brick.tex_lo.z; z < brick.tex_hi.z; ++z)
      for (int y = brick.tex_lo.y; y < brick.tex_hi.y; ++y)
        for (int x = brick.tex_lo.x; x < brick.tex_hi.x; ++x) float_scratch_[i++] = finite_voxel(values[volume.index(x, y, z)], top);
    glTextureSubImage3D(texture.id(), 0, 0, 0, 0, size.x, size.y, size.z, fmt.format, fmt.type, float_scratch_.data());
  } else {
    // Straight from the host volume: the unpack state walks the sub-box.
    glPixelStorei(GL_UNPACK_ROW_LENGTH, dims.x);
    glPixelStorei(GL_UNPACK_IMAGE_HEIGHT, dims.y);
    glPixelStorei(GL_UNPACK_SKIP_PIXELS, brick.tex_lo.x);
    glPixelStorei(GL_UNPACK_SKIP_ROWS, brick.tex_lo.y);
    glPixelStorei(GL_UNPACK_SKIP_IMAGES, brick.tex_lo.z);
    glTextureSubImage3D(texture.id(), 0, 0, 0, 0, size.x, size.y, size.z, fmt.format, fmt.type, volume.bytes().data());
    for (GLenum p : {GL_UNPACK_ROW_LENGTH, GL_UNPACK_IMAGE_HEIGHT, GL_UNPACK_SKIP_PIXELS, GL_UNPACK_SKIP_ROWS, GL_UNPACK_SKIP_IMAGES}) {
      glPixelStorei(p, 0);
    }
  }
  if (auto s = check_upload("a brick"); !s) return s.error();
  return texture;
}

core::Status BrickCache::check_upload(const char* what) const {
  if (const GLenum err = gpu::take_gl_error(); err != GL_NO_ERROR) {
    return core::make_error(core::ErrorCode::kGpu,
                            std::string("uploading ") + what + " failed (GL error " + std::to_string(err) + ")");
  }
  return {};
}

void BrickCache::erase(Map::iterator it, bool keep_texture) {
  Entry& entry = it->second;
  if (keep_texture && budget_bytes_ > 0 && entry.texture) {
    spares_.push_back(Spare{std::move(entry.texture), entry.internal_format, entry.size, entry.bytes});
    stats_.spare_bytes += entry.bytes;
  } else {
    stats_.bytes -= entry.bytes;
  }
  lru_.erase(entry.recency);
  entries_.erase(it);
  ++stats_.evictions;
}

void BrickCache::drop_spares(std::size_t limit) {
  std::size_t dropped = 0;
  std::size_t freed = 0;
  while (dropped < spares_.size() && stats_.bytes - freed > limit) freed += spares_[dropped++].bytes;
  spares_.erase(spares_.begin(), spares_.begin() + static_cast<std::ptrdiff_t>(dropped));
  stats_.bytes -= freed;
  stats_.spare_bytes -= freed;
}

gpu::Texture BrickCache::take_texture(GLenum internal_format, glm::ivec3 size, std::size_t bytes, bool& over_budget) {
  over_budget = false;
  const auto same_shape = [&](GLenum format, glm::ivec3 s) { return format == internal_format && s == size; };
  gpu::Texture texture;
  if (auto spare = std::find_if(spares_.begin(), spares_.end(), [&](const Spare& s) { return same_shape(s.internal_format, s.size); });
      spare != spares_.end()) {
    texture = std::move(spare->texture);
    stats_.bytes -= spare->bytes;
    stats_.spare_bytes -= spare->bytes;
    spares_.erase(spare);
  }
  if (!texture) {
    // Spares of other shapes go before any brick that may still be drawn.
    drop_spares(budget_bytes_ - std::min(budget_bytes_, bytes));
    if (budget_bytes_ > 0 && stats_.bytes + bytes > budget_bytes_) {
      // Bricks at the volume's faces are thinner than inner ones, so the oldest brick often has
      // another shape: one of the same shape among the few oldest goes first instead (it is
      // about as old; the LRU order only bends within this window).
      constexpr int kReuseWindow = 32;
      int looked = 0;
      for (auto it = lru_.rbegin(); it != lru_.rend() && looked < kReuseWindow; ++it) {
        auto entry = entries_.find(*it);
        if (entry->second.generation == generation_) continue;  // pinned: bound for this pass
        ++looked;
        if (same_shape(entry->second.internal_format, entry->second.size)) {
          texture = std::move(entry->second.texture);  // GL orders the upload after the draws that read it
          erase(entry);
          break;
        }
      }
    }
    if (budget_bytes_ > 0) {
      // Walk from the oldest end; `it` is the node after the candidate, so erasing keeps it valid.
      auto it = lru_.end();
      while (stats_.bytes + bytes > budget_bytes_ && it != lru_.begin()) {
        const auto candidate = std::prev(it);
        auto entry = entries_.find(*candidate);
        if (entry->second.generation == generation_) {  // pinned: bound for this pass
          it = candidate;
          continue;
        }
        if (!texture && same_shape(entry->second.internal_format, entry->second.size)) {
          texture = std::move(entry->second.texture);  // GL orders the upload after the draws that read it
        } else {
          evicted_since_flush_ += entry->second.bytes;
        }
        erase(entry);
      }
      // A deleted texture lives on until the commands that use it have run, so bricks evicted
      // within one frame would otherwise all stay allocated until its end (a whole volume's
      // worth on a long frame): waiting for the queued passes lets the driver free them,
      // bounding that to about half the budget more (glFlush alone left ~2x as much alive on a
      // loaded llvmpipe).
      if (evicted_since_flush_ >= budget_bytes_ / 2) {
        glFinish();
        evicted_since_flush_ = 0;
      }
      over_budget = stats_.bytes + bytes > budget_bytes_;
    }
  }
  if (texture) {
    ++stats_.texture_reuses;
    return texture;
  }
  texture = gpu::Texture::create(GL_TEXTURE_3D);
  glTextureStorage3D(texture.id(), 1, internal_format, size.x, size.y, size.z);
  return texture;
}

core::Result<GLuint> BrickCache::acquire(const std::shared_ptr<const core::Volume>& volume, const BrickLayout& layout,
                                         int brick, float* read_range, std::shared_ptr<const BrickCells>* uploaded_cells) {
  const Key key{volume.get(), layout.core_size, brick};
  auto it = entries_.find(key);
  if (it != entries_.end() && it->second.owner.expired()) {  // an old volume at a reused address
    erase(it);
    it = entries_.end();
  }
  if (it == entries_.end()) {
    const Brick& b = layout.bricks.at(static_cast<std::size_t>(brick));
    const std::size_t bytes = b.tex_voxels() * core::bytes_per_voxel(volume->type());
    auto texture = upload(volume, b, key, read_range, uploaded_cells);
    if (!texture) return texture.error();
    it = admit(key, volume, std::move(texture.value()), format_of(volume->type()).internal_format, b.tex_size(), bytes);
  } else {
    lru_.splice(lru_.begin(), lru_, it->second.recency);
  }
  it->second.generation = generation_;
  return it->second.texture.id();
}

BrickCache::Map::iterator BrickCache::admit(const Key& key, std::weak_ptr<const void> owner, gpu::Texture texture,
                                            GLenum internal_format, glm::ivec3 size, std::size_t bytes) {
  lru_.push_front(key);
  Entry entry;
  entry.owner = std::move(owner);
  entry.texture = std::move(texture);
  entry.internal_format = internal_format;
  entry.size = size;
  entry.bytes = bytes;
  entry.recency = lru_.begin();
  stats_.bytes += bytes;
  stats_.peak_bytes = std::max(stats_.peak_bytes, stats_.bytes);
  stats_.upload_bytes += bytes;
  ++stats_.uploads;
  return entries_.emplace(key, std::move(entry)).first;
}

void BrickCache::trim(std::size_t limit) {
  next_brick();
  drop_spares(limit);
  while (stats_.bytes > limit && !lru_.empty()) erase(entries_.find(lru_.back()));
}

void BrickCache::drop_expired() {
  for (auto it = entries_.begin(); it != entries_.end();) {
    auto next = std::next(it);
    if (it->second.owner.expired()) erase(it, true);  // its texture may take the next volume's brick
    it = next;
  }
  for (auto it = host_entries_.begin(); it != host_entries_.end();) {
    auto next = std::next(it);
    if (it->second.owner.expired()) erase_host(it);
    it = next;
  }
}

BrickCacheStats BrickCache::stats() const {
  BrickCacheStats s = stats_;
  s.entries = entries_.size();
  return s;
}

}  // namespace fluocast::render
