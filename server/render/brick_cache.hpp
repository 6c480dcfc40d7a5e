#pragma once
// GPU copies of bricks (render/brick_layout.hpp) under a byte budget, least recently used first
// out. Keyed by the host Volume's identity (held weakly: an entry never keeps host data alive and
// is dropped once its volume is gone), the layout's core size and the brick index. Bricks are
// uploaded straight from the host volume with GL unpack strides (no staging copy except for
// floats, whose NaN/Inf are mapped like the whole-volume path). Bricks acquired since the last
// next_brick() are pinned (they are bound for the pass being drawn); everything else may be
// evicted to make room, even bricks drawn earlier in the same frame (GL keeps a deleted texture
// alive until the commands using it have run). An evicted texture of the incoming brick's shape
// (format and size) is uploaded into instead of deleted: a new texture costs an allocation, and
// llvmpipe zero-fills every one. Textures of bricks whose volume is gone wait as spares for the
// next volume's bricks (a time series), counted as resident until reused or trimmed. GL thread only.
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <list>
#include <memory>
#include <unordered_map>
#include <vector>

#include "core/result.hpp"
#include "core/volume.hpp"
#include "gpu/gl_objects.hpp"
#include "render/brick_layout.hpp"
#include "render/brick_loader.hpp"
#include "render/streamed_brick_ranges.hpp"

namespace fluocast::render {

class HostLabelIds;  // render/host_label_ids.hpp

struct BrickCacheStats {
  std::uint64_t uploads = 0;       // bricks uploaded
  std::uint64_t evictions = 0;     // bricks dropped (budget or expired volume)
  std::uint64_t upload_bytes = 0;  // bytes uploaded over the cache's life
  std::uint64_t over_budget = 0;   // acquisitions that had to exceed the budget (pinned bricks alone exceed it)
  std::uint64_t texture_reuses = 0;  // uploads into an evicted brick's texture of the same shape (no new texture)
  std::size_t spare_bytes = 0;       // evicted textures kept for reuse now (part of `bytes`)
  std::size_t bytes = 0;           // resident now
  std::size_t peak_bytes = 0;      // most ever resident
  std::size_t entries = 0;
  // Host copies of streamed volumes' bricks (core::Volume::is_streamed), read through their
  // VoxelSource and kept in a host LRU under the host budget.
  std::uint64_t host_reads = 0;        // bricks read from a source
  std::uint64_t host_read_errors = 0;  // reads that failed
  std::size_t host_bytes = 0;          // host bytes held now
  std::size_t host_peak_bytes = 0;     // most ever held (a brick being read counts)
  // The brick loader (set_loader_threads > 0): reads off the render thread, queued nearest first.
  std::uint64_t loader_requests = 0;       // reads submitted to the loader
  std::uint64_t loader_prefetch_hits = 0;  // bricks the loader had read before the renderer needed them
  std::uint64_t loader_drops = 0;          // stale requests dropped (a newer list, or the volume gone)
  std::uint64_t loader_waits = 0;          // times the render thread waited for a read
  std::uint64_t loader_wait_us = 0;        // how long it waited, in total
  std::size_t host_in_flight_bytes = 0;    // host bytes reserved for reads queued or running now
};

class BrickCache {
 public:
  explicit BrickCache(std::size_t budget_bytes) : budget_bytes_(budget_bytes) {}
  BrickCache(const BrickCache&) = delete;
  BrickCache& operator=(const BrickCache&) = delete;

  // The texture of brick `brick` of `volume` under `layout`, uploaded when missing. A streamed
  // volume's brick comes from the host LRU or is read through its source now; `read_range`, when
  // set, receives the normalized value range of a brick read now (brick_value_ranges' units)
  // and is left alone otherwise. `uploaded_cells`, when set, receives the exact occupancy cells
  // of a streamed brick uploaded now (with set_exact_cells; BrickOccupancy::refine), computed
  // where its box was read; it is left alone otherwise. A failed read is an error value naming
  // what failed.
  core::Result<GLuint> acquire(const std::shared_ptr<const core::Volume>& volume, const BrickLayout& layout, int brick,
                               float* read_range = nullptr, std::shared_ptr<const BrickCells>* uploaded_cells = nullptr);
  // Streamed bricks of volumes with a range grid (core::surveyed_source) come with their exact
  // occupancy cells (streamed_cell_size's edge), computed where they are read (the loader's
  // threads) and held with the host copy, their bytes counted against the host budget.
  void set_exact_cells(bool on) { exact_cells_ = on; }
  // Host bytes streamed bricks may hold, bricks queued or being read included (0 = keep none
  // beyond the one being uploaded).
  void set_host_budget(std::size_t bytes) { host_budget_bytes_ = bytes; }
  std::size_t host_budget_bytes() const { return host_budget_bytes_; }
  // Reads streamed bricks on this many loader threads (brick_loader.hpp), at most `max_queued`
  // waiting; 0 reads them on the calling thread when first drawn.
  void set_loader_threads(int threads, std::size_t max_queued = 16);
  // The streamed bricks a pass (or a prefetch) will acquire, in that order: plan_begin, one
  // plan_add per brick and channel, plan_end. The loader reads ahead in this order as far as the
  // host budget and its queue allow; queued requests of the previous plan that are not in this
  // one are dropped. kDraw protects the planned bricks already on the host until they are
  // acquired; kNextTimepoint may evict bricks not planned; kAround uses free budget only.
  // Bricks resident on the GPU are skipped. No-ops without a loader.
  enum class PlanKind { kDraw, kNextTimepoint, kAround };
  void plan_begin(PlanKind kind);
  void plan_add(const std::shared_ptr<const core::Volume>& volume, const BrickLayout& layout, int brick);
  void plan_end();
  bool loading() const { return loader_ != nullptr; }
  // The R32UI texture of brick `brick` of the label IDs `ids` (layout.dims, sampled nearest),
  // uploaded when missing; the same budget, LRU and pinning as the channel bricks
  // (brick_label_cache.cpp).
  core::Result<GLuint> acquire_labels(const std::shared_ptr<const HostLabelIds>& ids, const BrickLayout& layout,
                                      int brick);
  // Unpins the bricks acquired so far (call before acquiring the next brick's channels).
  void next_brick() { ++generation_; }
  // Drops bricks whose volume is gone.
  void drop_expired();
  // The render thread shares one GPU budget between bricks and whole-volume textures, so the
  // bricks' share changes between frames (0 = unlimited).
  void set_budget(std::size_t bytes) { budget_bytes_ = bytes; }
  // Evicts least recently used bricks until at most `limit` bytes stay; between frames only
  // (it unpins the last pass's bricks).
  void trim(std::size_t limit);

  BrickCacheStats stats() const;
  std::size_t budget_bytes() const { return budget_bytes_; }

 private:
  struct Key {
    const void* volume = nullptr;  // the host data: a core::Volume or label IDs
    int core_size = 0;
    int brick = 0;
    bool operator==(const Key&) const = default;
  };
  struct KeyHash {
    std::size_t operator()(const Key& k) const {
      return std::hash<const void*>()(k.volume) ^ (static_cast<std::size_t>(k.brick) * 0x9E3779B97F4A7C15ull) ^
             static_cast<std::size_t>(k.core_size);
    }
  };
  struct Entry {
    std::weak_ptr<const void> owner;
    gpu::Texture texture;
    GLenum internal_format = 0;
    glm::ivec3 size{0};
    std::size_t bytes = 0;
    std::uint64_t generation = 0;
    std::list<Key>::iterator recency;
  };
  using Map = std::unordered_map<Key, Entry, KeyHash>;
  // An evicted brick's texture kept for the next upload of its shape; its bytes stay in stats_.bytes.
  struct Spare {
    gpu::Texture texture;
    GLenum internal_format = 0;
    glm::ivec3 size{0};
    std::size_t bytes = 0;
  };
  // Drops an entry; its texture becomes a spare when `keep_texture` (and a budget bounds spares).
  void erase(Map::iterator it, bool keep_texture = false);
  void drop_spares(std::size_t limit);  // deletes spares, oldest first, until at most `limit` bytes are resident
  // A texture with storage for a brick of this shape: a spare or an evicted unpinned brick's of
  // the same shape, else a new one, after evicting unpinned bricks (oldest first) until it fits.
  // `over_budget` tells whether it could not fit.
  gpu::Texture take_texture(GLenum internal_format, glm::ivec3 size, std::size_t bytes, bool& over_budget);
  // Files a freshly uploaded brick as the most recent entry and counts its bytes and upload.
  Map::iterator admit(const Key& key, std::weak_ptr<const void> owner, gpu::Texture texture, GLenum internal_format,
                      glm::ivec3 size, std::size_t bytes);
  core::Result<gpu::Texture> upload(const std::shared_ptr<const core::Volume>& volume, const Brick& brick, const Key& key,
                                    float* read_range, std::shared_ptr<const BrickCells>* uploaded_cells);
  // The host copy of a streamed volume's brick (kept in the host LRU when the budget allows) and
  // its cells (set_exact_cells).
  core::Result<std::shared_ptr<const std::vector<std::byte>>> host_brick(const std::shared_ptr<const core::Volume>& volume,
                                                                         const Brick& brick, const Key& key, float* read_range,
                                                                         std::shared_ptr<const BrickCells>& cells);
  // The edge of the exact cells a streamed brick of `volume` comes with (0: none) and the host
  // bytes it holds with them.
  int exact_cell_size(const core::Volume& volume) const;
  std::size_t host_bytes_of(const core::Volume& volume, glm::ivec3 origin, glm::ivec3 size) const;
  // Host copies outlive their GPU copies (a re-upload needs no disk read), so they hold their
  // volume weakly themselves: an entry of a dead volume is never found for a new one at its address.
  struct HostEntry {
    std::weak_ptr<const core::Volume> owner;
    std::shared_ptr<const std::vector<std::byte>> bytes;
    std::list<Key>::iterator recency;
    std::size_t held = 0;  // host budget bytes: the box and its cells
    std::shared_ptr<const BrickCells> cells;
    float range[2] = {0.0f, 0.0f};
    bool prefetched = false;       // read by the loader ahead of its use, not yet acquired
    std::uint64_t protect_plan = 0;  // == plan_id_: planned for the pass being drawn, not acquired yet
  };
  using HostMap = std::unordered_map<Key, HostEntry, KeyHash>;
  void erase_host(HostMap::iterator it);
  core::Result<gpu::Texture> upload_labels(const HostLabelIds& ids, const Brick& brick);
  core::Status check_upload(const char* what) const;  // the GL error of an upload as a value
  std::vector<std::uint32_t> label_scratch_;  // a sparse label brick's box, reused between uploads

  std::size_t budget_bytes_;  // 0 = unlimited
  Map entries_;
  std::list<Key> lru_;  // front = most recent
  std::vector<Spare> spares_;  // oldest first
  std::uint64_t generation_ = 1;
  BrickCacheStats stats_;
  std::vector<float> float_scratch_;  // float bricks with NaN/Inf mapped (capacity kept)
  std::size_t host_budget_bytes_ = 0;
  bool exact_cells_ = false;
  std::size_t evicted_since_flush_ = 0;  // GPU bytes evicted since the last glFlush
  HostMap host_entries_;  // keyed like entries_; dropped with the GPU entries' expired volumes
  std::list<Key> host_lru_;

  // The loader's side (loader_ set): reads queued or running, each with its reserved bytes.
  struct Flight {
    std::uint64_t ticket = 0;
    std::size_t bytes = 0;
    std::weak_ptr<const core::Volume> owner;
    std::uint64_t protect_plan = 0;  // as HostEntry::protect_plan, once filed
    std::uint64_t in_plan = 0;       // the last plan that listed it
  };
  struct PlanItem {
    std::weak_ptr<const core::Volume> volume;
    Key key;
    glm::ivec3 origin{0};
    glm::ivec3 size{0};
    std::size_t bytes = 0;
  };
  core::Result<std::shared_ptr<const std::vector<std::byte>>> loaded_brick(const std::shared_ptr<const core::Volume>& volume,
                                                                           const Brick& brick, const Key& key,
                                                                           float* read_range,
                                                                           std::shared_ptr<const BrickCells>& cells);
  // Files finished reads as host entries (or releases them); a failed read of `waiting` is
  // returned through `waiting_status`.
  void file_results(const Key* waiting = nullptr, core::Status* waiting_status = nullptr);
  // Reserves `bytes` of the host budget for a read, evicting host bricks not protected (kAround:
  // none). `urgent` (needed now) may evict protected ones and, as a last resort, exceed the
  // budget by this one brick, as the synchronous path does.
  bool reserve(std::size_t bytes, bool urgent, bool may_evict = true);
  bool submit_read(const std::shared_ptr<const core::Volume>& volume, const Key& key, glm::ivec3 origin, glm::ivec3 size,
                   std::size_t bytes, bool urgent);
  void release(std::size_t bytes) { stats_.host_in_flight_bytes -= bytes; }
  void note_host_peak() {
    stats_.host_peak_bytes = std::max(stats_.host_peak_bytes, stats_.host_bytes + stats_.host_in_flight_bytes);
  }
  void issue_ahead();
  void drop_queued(bool count_stale);
  std::unordered_map<Key, Flight, KeyHash> flights_;
  std::unordered_map<std::uint64_t, Key> ticket_keys_;
  std::vector<PlanItem> plan_;  // capacity kept
  std::size_t plan_next_ = 0;   // first plan item not yet issued
  PlanKind plan_kind_ = PlanKind::kDraw;
  std::uint64_t plan_id_ = 0;
  std::uint64_t next_ticket_ = 1;
  std::vector<BrickLoadResult> results_;       // scratch, capacity kept
  std::vector<BrickLoadRequest> cancelled_;    // scratch, capacity kept
  std::unique_ptr<BrickLoader> loader_;  // last: its threads stop before the rest goes
};

}  // namespace fluocast::render
