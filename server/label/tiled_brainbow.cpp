#include "label/tiled_brainbow.hpp"

#include <algorithm>
#include <array>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <string>

#include <glm/common.hpp>

#include "core/value_range_grid.hpp"
#include "label/gpu_label_job.hpp"

namespace fluocast::label {

namespace {

constexpr int kBrick = render::HostLabelIds::kBrickEdge;
constexpr std::size_t kBrickVoxels = static_cast<std::size_t>(kBrick) * kBrick * kBrick;
constexpr int kMaxHalo = 32;  // at most a brick: a core's far slab stays inside the core
// A tile box is cropped to its foreground plus this: the cell measure reads a 5×5×3 stencil of
// gradients (central differences), i.e. 3 voxels, so no foreground voxel's measure changes.
constexpr int kCropMargin = 4;

core::Error invalid(std::string message) { return core::make_error(core::ErrorCode::kInvalidArgument, std::move(message)); }

std::string mib(std::size_t bytes) { return std::to_string(std::max<std::size_t>(bytes >> 20, 1)) + " MiB"; }

std::size_t voxels_of(glm::ivec3 size) {
  return static_cast<std::size_t>(size.x) * static_cast<std::size_t>(size.y) * static_cast<std::size_t>(size.z);
}

// Storage value i of a box read with read_box (x fastest, `type`).
double raw_value(std::span<const std::byte> raw, core::DataType type, std::size_t i) {
  switch (type) {
    case core::DataType::kU8: return static_cast<double>(static_cast<std::uint8_t>(raw[i]));
    case core::DataType::kU16: {
      std::uint16_t v;
      std::memcpy(&v, raw.data() + i * 2, 2);
      return v;
    }
    case core::DataType::kF32: {
      float v;
      std::memcpy(&v, raw.data() + i * 4, 4);
      return v;
    }
  }
  return 0.0;
}

}  // namespace

int tile_core_for_budget(std::size_t budget_bytes, const BrainbowParams& params, int halo, int largest) {
  for (int core = largest / kBrick * kBrick; core >= kBrick; core -= kBrick) {
    if (brainbow_gpu_bytes(glm::ivec3(core + 2 * halo), params) <= budget_bytes) return core;
  }
  return 0;
}

core::Result<std::unique_ptr<TiledBrainbow>> TiledBrainbow::create(std::shared_ptr<const core::Volume> channel,
                                                                   BrainbowParams params, TiledBrainbowOptions options) {
  if (!channel) return invalid("no channel to label");
  if (auto s = validate(params); !s) return s.error();
  const glm::ivec3 dims = channel->dims();
  if (glm::any(glm::lessThanEqual(dims, glm::ivec3(0)))) return invalid("the channel holds no voxels");
  if (options.tile_core < kBrick || options.tile_core % kBrick != 0) {
    return invalid("the tile core must be a positive multiple of " + std::to_string(kBrick) + " voxels");
  }
  if (options.halo < 1 || options.halo > kMaxHalo) {
    return invalid("the tile halo must be 1.." + std::to_string(kMaxHalo) + " voxels");
  }
  if (!(options.min_agreement > 0.0 && options.min_agreement <= 1.0)) return invalid("the agreement must lie in (0, 1]");
  std::unique_ptr<TiledBrainbow> out(new TiledBrainbow());
  out->dims_ = dims;
  out->grid_ = (dims + options.tile_core - 1) / options.tile_core;
  out->inverse_scale_ = intensity_inverse_scale(*channel);
  if (const auto* surveyed = core::surveyed_source(*channel); surveyed != nullptr) {
    out->ranges_ = surveyed->ranges();
  } else if (!channel->is_streamed()) {
    // One pass over memory (2.25 MiB at most) so empty tiles are skipped the same way.
    auto ranges = std::make_shared<core::ValueRangeGrid>(dims, channel->type());
    ranges->merge_box({0, 0, 0}, dims, channel->bytes());
    out->own_ranges_ = std::move(ranges);
    out->ranges_ = out->own_ranges_.get();
  }
  out->channel_ = std::move(channel);
  out->params_ = std::move(params);
  out->options_ = options;
  out->provisional_.emplace_back();  // ID 0: background
  out->skipped_.assign(voxels_of(out->grid_), false);
  out->stats_.tile_core = options.tile_core;
  out->stats_.halo = options.halo;
  return out;
}

BrainbowTile TiledBrainbow::tile_at(glm::ivec3 g) const {
  BrainbowTile t;
  t.grid = g;
  t.index = (static_cast<std::size_t>(g.z) * static_cast<std::size_t>(grid_.y) + static_cast<std::size_t>(g.y)) *
                static_cast<std::size_t>(grid_.x) + static_cast<std::size_t>(g.x);
  t.core_lo = g * options_.tile_core;
  t.core_hi = glm::min(t.core_lo + options_.tile_core, dims_);
  t.lo = glm::max(t.core_lo - options_.halo, glm::ivec3(0));
  t.hi = glm::min(t.core_hi + options_.halo, dims_);
  return t;
}

glm::ivec3 TiledBrainbow::later_neighbour(int k) {
  // Offsets in raster order (x fastest) after (0, 0, 0): (1,0,0), then the row above, then the
  // layer above.
  static const std::array<glm::ivec3, kLaterNeighbours> kOffsets = [] {
    std::array<glm::ivec3, kLaterNeighbours> out{};
    int n = 0;
    for (int z = -1; z <= 1; ++z)
      for (int y = -1; y <= 1; ++y)
        for (int x = -1; x <= 1; ++x) {
          if (z > 0 || (z == 0 && (y > 0 || (y == 0 && x > 0)))) out[static_cast<std::size_t>(n++)] = glm::ivec3(x, y, z);
        }
    return out;
  }();
  return kOffsets[static_cast<std::size_t>(k)];
}

bool TiledBrainbow::meets_only_across(glm::ivec3 g, glm::ivec3 offset) const {
  // The block of tiles the two span: each tile of it reads the whole edge column or corner block
  // in its box, so one that holds foreground links the two through its face slabs already (its
  // IDs there, halo-only ones too, meet both), and comparing the small slab directly only adds
  // merges of what two tiles labelled near their box corners, with the least context.
  for (int z = 0; z <= std::abs(offset.z); ++z)
    for (int y = 0; y <= std::abs(offset.y); ++y)
      for (int x = 0; x <= std::abs(offset.x); ++x) {
        const glm::ivec3 step = glm::ivec3(x, y, z) * offset;  // offset components are -1, 0 or 1
        if (step == glm::ivec3(0) || step == offset) continue;
        if (may_hold_foreground(tile_at(g + step))) return false;
      }
  return true;
}

bool TiledBrainbow::may_hold_foreground(const BrainbowTile& tile) const {
  if (ranges_ == nullptr) return true;
  const auto span = ranges_->range_over(tile.core_lo, tile.core_hi);
  if (span.nan_or_negative_infinity || span.positive_infinity) return true;
  const bool is_float = channel_->type() == core::DataType::kF32;
  if (span.lo > span.hi) return 0.0f >= params_.foreground_threshold;  // no finite voxel
  return normalized_value(span.hi, inverse_scale_, is_float) >= params_.foreground_threshold;
}

std::optional<BrainbowTile> TiledBrainbow::next_tile() {
  const std::size_t total = voxels_of(grid_);
  while (next_ < total) {
    const std::size_t i = next_++;
    const glm::ivec3 g(static_cast<int>(i % grid_.x), static_cast<int>(i / grid_.x % grid_.y),
                       static_cast<int>(i / grid_.x / grid_.y));
    BrainbowTile tile = tile_at(g);
    if (may_hold_foreground(tile)) {
      pending_.push_back(i);
      return tile;
    }
    ++stats_.tiles_skipped;
    skipped_[i] = true;
    for (int k = 0; k < kLaterNeighbours; ++k) {  // its earlier neighbours' slabs have no one to meet
      if (auto it = faces_.find({i, k}); it != faces_.end()) {
        face_bytes_ -= it->second.ids.size() * sizeof(std::uint32_t);
        faces_.erase(it);
      }
    }
  }
  return std::nullopt;
}

core::Result<TileIntensity> read_brainbow_tile(const core::Volume& channel, double inverse_scale, float threshold,
                                               const BrainbowTile& tile) {
  TileIntensity out;
  out.tile = tile;
  const glm::ivec3 size = tile.size();
  const std::size_t n = voxels_of(size);
  const core::DataType type = channel.type();
  const std::size_t bpv = core::bytes_per_voxel(type);
  std::vector<std::byte> raw(n * bpv);
  if (auto s = channel.read_box(tile.lo, size, raw); !s) return s.error();
  out.voxels_read = n;
  std::vector<float> normalized(n);
  const bool is_float = type == core::DataType::kF32;
  glm::ivec3 lo(std::numeric_limits<int>::max()), hi(std::numeric_limits<int>::min());
  std::size_t i = 0;
  for (int z = 0; z < size.z; ++z)
    for (int y = 0; y < size.y; ++y)
      for (int x = 0; x < size.x; ++x, ++i) {
        normalized[i] = normalized_value(raw_value(raw, type, i), inverse_scale, is_float);
        if (normalized[i] >= threshold) {
          lo = glm::min(lo, glm::ivec3(x, y, z));
          hi = glm::max(hi, glm::ivec3(x, y, z));
        }
      }
  if (lo.x > hi.x) {  // no foreground voxel: nothing to label
    out.tile.hi = out.tile.lo;
    return out;
  }
  // The foreground's box plus the measure's reach (stencil and gradients: 3 voxels), in the tile box.
  lo = glm::max(lo - kCropMargin, glm::ivec3(0));
  hi = glm::min(hi + 1 + kCropMargin, size);
  out.tile.lo = tile.lo + lo;
  out.tile.hi = tile.lo + hi;
  const glm::ivec3 crop = hi - lo;
  out.raw.resize(voxels_of(crop) * bpv);
  out.normalized.resize(voxels_of(crop));
  std::size_t o = 0;
  for (int z = lo.z; z < hi.z; ++z)
    for (int y = lo.y; y < hi.y; ++y) {
      const std::size_t row = (static_cast<std::size_t>(z) * size.y + static_cast<std::size_t>(y)) * size.x + static_cast<std::size_t>(lo.x);
      std::copy_n(normalized.begin() + static_cast<std::ptrdiff_t>(row), crop.x, out.normalized.begin() + static_cast<std::ptrdiff_t>(o));
      std::copy_n(raw.begin() + static_cast<std::ptrdiff_t>(row * bpv), static_cast<std::size_t>(crop.x) * bpv,
                  out.raw.begin() + static_cast<std::ptrdiff_t>(o * bpv));
      o += static_cast<std::size_t>(crop.x);
    }
  return out;
}

core::Result<TileIntensity> TiledBrainbow::read_tile(const BrainbowTile& tile) const {
  return read_brainbow_tile(*channel_, inverse_scale_, params_.foreground_threshold, tile);
}

std::size_t TiledBrainbow::tiles_total() const { return voxels_of(grid_); }

double TiledBrainbow::fraction() const {
  const std::size_t total = tiles_total();
  return total == 0 ? 1.0 : static_cast<double>(tiles_handled()) / static_cast<double>(total);
}

std::uint32_t TiledBrainbow::find(std::uint32_t p) {
  while (provisional_[p].parent != p) {
    provisional_[p].parent = provisional_[provisional_[p].parent].parent;
    p = provisional_[p].parent;
  }
  return p;
}

void TiledBrainbow::unite(std::uint32_t a, std::uint32_t b) {
  a = find(a);
  b = find(b);
  if (a == b) return;
  // The smaller provisional ID stays the root: numbering by first appearance does not depend on
  // the order of the merges.
  if (b < a) std::swap(a, b);
  provisional_[b].parent = a;
  ++stats_.merges;
}

core::Status TiledBrainbow::check_bookkeeping() {
  const std::size_t bytes = provisional_.size() * sizeof(Provisional) + face_bytes_ +
                            touching_.size() * sizeof(touching_.front()) + bricks_.size() * sizeof(Brick);
  stats_.peak_bookkeeping_bytes = std::max(stats_.peak_bookkeeping_bytes, bytes);
  if (bytes > options_.max_bookkeeping_bytes) {
    return core::make_error(core::ErrorCode::kResourceExhausted,
                            "Brainbow in tiles needs more than " + mib(options_.max_bookkeeping_bytes) +
                                " of bookkeeping for this channel; raise the foreground threshold or label a cropped region");
  }
  return {};
}

std::uint32_t TiledBrainbow::provisional_at(const std::vector<std::uint32_t>& ids, const BrainbowTile& box,
                                            glm::ivec3 voxel) const {
  // Outside the cropped box there is no foreground.
  if (glm::any(glm::lessThan(voxel, box.lo)) || glm::any(glm::greaterThanEqual(voxel, box.hi))) return 0;
  const glm::ivec3 l = voxel - box.lo, size = box.size();
  return ids[(static_cast<std::size_t>(l.z) * static_cast<std::size_t>(size.y) + static_cast<std::size_t>(l.y)) *
                 static_cast<std::size_t>(size.x) + static_cast<std::size_t>(l.x)];
}

TiledBrainbow::Face TiledBrainbow::face_of(const std::vector<std::uint32_t>& ids, const BrainbowTile& tile, glm::ivec3 lo,
                                           glm::ivec3 hi) const {
  Face face;
  face.lo = lo;
  face.size = hi - lo;
  face.ids.reserve(voxels_of(face.size));
  for (int z = lo.z; z < hi.z; ++z)
    for (int y = lo.y; y < hi.y; ++y)
      for (int x = lo.x; x < hi.x; ++x) face.ids.push_back(provisional_at(ids, tile, {x, y, z}));
  return face;
}

void TiledBrainbow::compare_face(const Face& earlier, const Face& ours) {
  // Both tiles labelled the slab's voxels (one as core, one as halo, on each side of the face).
  std::unordered_map<std::uint32_t, std::uint32_t> count_earlier, count_ours;
  std::unordered_map<std::uint64_t, std::uint32_t> shared;
  for (std::size_t i = 0; i < earlier.ids.size(); ++i) {
    const std::uint32_t a = earlier.ids[i], b = ours.ids[i];
    if (a != 0) ++count_earlier[a];
    if (b != 0) ++count_ours[b];
    if (a != 0 && b != 0) ++shared[(static_cast<std::uint64_t>(a) << 32) | b];
  }
  // Each ID's best partner across the face (most shared voxels; ties: the smaller ID). Only mutual
  // best partners merge, one to one: a fragment or a cell that one tile split never chains two
  // cells of the other tile together.
  std::unordered_map<std::uint32_t, std::pair<std::uint32_t, std::uint32_t>> best_earlier, best_ours;  // id → (shared, partner)
  const auto better = [](std::pair<std::uint32_t, std::uint32_t>& best, std::uint32_t n, std::uint32_t partner) {
    if (n > best.first || (n == best.first && partner < best.second)) best = {n, partner};
  };
  for (const auto& [key, n] : shared) {
    const auto a = static_cast<std::uint32_t>(key >> 32), b = static_cast<std::uint32_t>(key & 0xffffffffu);
    better(best_earlier[a], n, b);
    better(best_ours[b], n, a);
  }
  std::vector<std::pair<std::uint32_t, std::uint32_t>> merges;
  for (const auto& [a, best] : best_earlier) {
    const auto [n, b] = best;
    if (best_ours[b].second != a) continue;
    const std::uint32_t smaller = std::min(count_earlier[a], count_ours[b]);
    if (static_cast<double>(n) >= options_.min_agreement * static_cast<double>(smaller)) merges.emplace_back(a, b);
  }
  std::sort(merges.begin(), merges.end());  // deterministic order (unordered_map iteration is not)
  for (const auto& [a, b] : merges) unite(a, b);
}

core::Status TiledBrainbow::add(const TileIntensity& input, const LabelVolume& ids) {
  const BrainbowTile& tile = input.tile;
  if (pending_.empty() || pending_.front() != tile.index) {
    return invalid("tiles must be added in the order next_tile() gives them");
  }
  const glm::ivec3 box = tile.size();
  const std::size_t n = voxels_of(box);
  const core::DataType type = channel_->type();
  if (ids.dims != box || ids.ids.size() != n || input.raw.size() != n * core::bytes_per_voxel(type)) {
    return invalid("the tile's IDs or intensities do not match its box");
  }
  pending_.pop_front();
  ++stats_.tiles;
  stats_.voxels_read += input.voxels_read;

  // Provisional IDs for every ID of the box (halo-only ones too: they may link two faces).
  std::vector<std::uint32_t> prov(n, 0u);
  std::unordered_map<std::uint32_t, std::uint32_t> local;
  std::uint32_t last_raw = 0, last_prov = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint32_t raw = ids.ids[i];
    if (raw == 0) continue;
    if (raw != last_raw) {
      auto [it, fresh] = local.try_emplace(raw, static_cast<std::uint32_t>(provisional_.size()));
      if (fresh) {
        if (provisional_.size() >= 0xffffffffu) {
          return core::make_error(core::ErrorCode::kResourceExhausted, "too many provisional IDs for Brainbow in tiles");
        }
        Provisional p;
        p.parent = it->second;
        provisional_.push_back(p);
      }
      last_raw = raw;
      last_prov = it->second;
    }
    prov[i] = last_prov;
  }
  stats_.provisional += local.size();
  if (auto s = check_bookkeeping(); !s) return s;

  // Statistics and touching pairs of the core's voxels (the halo belongs to the neighbours).
  std::vector<std::pair<std::uint32_t, std::uint32_t>> touching;
  const std::size_t sy = static_cast<std::size_t>(box.x), sz = sy * static_cast<std::size_t>(box.y);
  const glm::ivec3 core_lo = glm::max(tile.core_lo, tile.lo), core_hi = glm::min(tile.core_hi, tile.hi);
  for (int z = core_lo.z; z < core_hi.z; ++z)
    for (int y = core_lo.y; y < core_hi.y; ++y)
      for (int x = core_lo.x; x < core_hi.x; ++x) {
        const glm::ivec3 l = glm::ivec3(x, y, z) - tile.lo;
        const std::size_t i = static_cast<std::size_t>(l.z) * sz + static_cast<std::size_t>(l.y) * sy + static_cast<std::size_t>(l.x);
        const std::uint32_t p = prov[i];
        if (p == 0) continue;
        provisional_[p].sums.add({x, y, z}, raw_value(input.raw, type, i));
        // Forward half of the 26-neighbourhood within the box (as adjacent_ids does).
        for (int dz = 0; dz <= 1; ++dz)
          for (int dy = -1; dy <= 1; ++dy)
            for (int dx = -1; dx <= 1; ++dx) {
              if (dz == 0 && (dy < 0 || (dy == 0 && dx <= 0))) continue;
              const glm::ivec3 q = l + glm::ivec3(dx, dy, dz);
              if (glm::any(glm::lessThan(q, glm::ivec3(0))) || glm::any(glm::greaterThanEqual(q, box))) continue;
              const std::uint32_t o = prov[static_cast<std::size_t>(q.z) * sz + static_cast<std::size_t>(q.y) * sy +
                                           static_cast<std::size_t>(q.x)];
              if (o != 0 && o != p) touching.emplace_back(std::min(o, p), std::max(o, p));
            }
      }
  std::sort(touching.begin(), touching.end());
  touching.erase(std::unique(touching.begin(), touching.end()), touching.end());
  touching_.insert(touching_.end(), touching.begin(), touching.end());

  // Stitch with the earlier neighbours (faces, edges and corners), then leave our slabs for the
  // later ones.
  for (int k = 0; k < kLaterNeighbours; ++k) {
    auto it = faces_.find({tile.index, k});
    if (it == faces_.end()) continue;
    const Face ours = face_of(prov, tile, it->second.lo, it->second.lo + it->second.size);
    compare_face(it->second, ours);
    face_bytes_ -= it->second.ids.size() * sizeof(std::uint32_t);
    faces_.erase(it);
  }
  for (int k = 0; k < kLaterNeighbours; ++k) {
    const glm::ivec3 offset = later_neighbour(k);
    const glm::ivec3 g = tile.grid + offset;
    if (glm::any(glm::lessThan(g, glm::ivec3(0))) || glm::any(glm::greaterThanEqual(g, grid_))) continue;
    const std::size_t neighbour = (static_cast<std::size_t>(g.z) * static_cast<std::size_t>(grid_.y) +
                                   static_cast<std::size_t>(g.y)) * static_cast<std::size_t>(grid_.x) +
                                  static_cast<std::size_t>(g.x);
    if (skipped_[neighbour] || !meets_only_across(tile.grid, offset)) continue;
    // Along an axis the neighbour shares: our core; across one: the slab of `halo` voxels on each
    // side of the plane between the two cores (both tiles labelled it, one as core, one as halo).
    glm::ivec3 lo = tile.core_lo, hi = tile.core_hi;
    for (int axis = 0; axis < 3; ++axis) {
      if (offset[axis] == 0) continue;
      const int plane = offset[axis] > 0 ? tile.core_hi[axis] : tile.core_lo[axis];
      lo[axis] = std::max(plane - options_.halo, 0);
      hi[axis] = std::min(plane + options_.halo, dims_[axis]);
    }
    Face face = face_of(prov, tile, lo, hi);
    face_bytes_ += face.ids.size() * sizeof(std::uint32_t);
    faces_[{neighbour, k}] = std::move(face);
  }

  // The core's 32³ output bricks, as provisional IDs (renamed in finish()).
  for (int bz = tile.core_lo.z; bz < tile.core_hi.z; bz += kBrick)
    for (int by = tile.core_lo.y; by < tile.core_hi.y; by += kBrick)
      for (int bx = tile.core_lo.x; bx < tile.core_hi.x; bx += kBrick) {
        const glm::ivec3 origin(bx, by, bz);
        if (glm::any(glm::greaterThanEqual(origin, tile.hi)) || glm::any(glm::lessThanEqual(origin + kBrick, tile.lo))) {
          continue;  // outside the cropped box: no foreground
        }
        Brick brick;
        brick.origin = origin;
        brick.palette.push_back(0);
        brick.index.assign(kBrickVoxels, 0);
        std::unordered_map<std::uint32_t, std::uint16_t> slot;
        const glm::ivec3 end = glm::min(brick.origin + kBrick, tile.core_hi);
        for (int z = bz; z < end.z; ++z)
          for (int y = by; y < end.y; ++y)
            for (int x = bx; x < end.x; ++x) {
              const std::uint32_t p = provisional_at(prov, tile, {x, y, z});
              if (p == 0) continue;
              auto [it, fresh] = slot.try_emplace(p, static_cast<std::uint16_t>(brick.palette.size()));
              if (fresh) brick.palette.push_back(p);
              brick.index[(static_cast<std::size_t>(z - bz) * kBrick + static_cast<std::size_t>(y - by)) * kBrick +
                          static_cast<std::size_t>(x - bx)] = it->second;
            }
        if (brick.palette.size() == 1) continue;
        brick_bytes_ += brick.palette.size() * sizeof(std::uint32_t) + kBrickVoxels * sizeof(std::uint16_t);
        if (brick_bytes_ > options_.max_label_bytes) {
          return core::make_error(core::ErrorCode::kResourceExhausted,
                                  "the Brainbow labels of this channel fill more than " + mib(options_.max_label_bytes) +
                                      " of 32³ bricks; raise the foreground threshold or label a cropped region");
        }
        bricks_.push_back(std::move(brick));
      }
  return check_bookkeeping();
}

core::Result<TiledBrainbowResult> TiledBrainbow::finish() {
  if (!pending_.empty() || next_ < voxels_of(grid_)) return core::make_error(core::ErrorCode::kInternal, "tiles are left to label");
  const auto count = static_cast<std::uint32_t>(provisional_.size());
  for (std::uint32_t p = 1; p < count; ++p) {
    const std::uint32_t r = find(p);
    if (r != p && provisional_[p].sums.voxels != 0) provisional_[r].sums.merge(provisional_[p].sums);
  }
  // Final IDs 1..K by the smallest provisional ID of each merged set (tile order, then box order).
  std::vector<std::uint32_t> final_id(count, 0u);
  TiledBrainbowResult out = std::move(stats_);
  std::uint32_t k = 0;
  for (std::uint32_t p = 1; p < count; ++p) {
    const std::uint32_t r = find(p);
    const ComponentSums& s = provisional_[r].sums;
    if (s.voxels == 0 || final_id[r] != 0) continue;
    final_id[r] = ++k;
    out.table.foreground_voxels += s.voxels;
    out.table.components.push_back(s.stats(k, channel_->spacing_um(), true));
  }
  const auto final_of = [&](std::uint32_t p) { return p == 0 ? 0u : final_id[find(p)]; };

  std::vector<std::uint32_t> ids(k);
  for (std::uint32_t i = 0; i < k; ++i) ids[i] = i + 1;
  std::vector<std::pair<std::uint32_t, std::uint32_t>> touching;
  touching.reserve(touching_.size());
  for (auto [a, b] : touching_) {
    const std::uint32_t fa = final_of(a), fb = final_of(b);
    if (fa != 0 && fb != 0 && fa != fb) touching.emplace_back(std::min(fa, fb), std::max(fa, fb));
  }
  touching_ = {};
  std::sort(touching.begin(), touching.end());
  touching.erase(std::unique(touching.begin(), touching.end()), touching.end());
  out.colors = assign_colors(ids, touching, params_.seed);
  auto lookup = dense_color_lookup(out.colors);
  if (!lookup) return lookup.error();
  out.lookup = std::move(*lookup);

  render::SparseLabelIdsBuilder builder(dims_, options_.max_label_bytes);
  std::vector<std::uint32_t> expanded(kBrickVoxels);
  for (Brick& brick : bricks_) {
    for (auto& p : brick.palette) p = final_of(p);
    for (std::size_t i = 0; i < kBrickVoxels; ++i) expanded[i] = brick.palette[brick.index[i]];
    builder.add_brick(brick.origin, expanded);
    brick = Brick{};
  }
  bricks_ = {};
  auto labels = builder.finish();
  if (!labels) return labels.error();
  out.labels = std::move(*labels);
  if (k == 0) return core::make_error(core::ErrorCode::kNotFound, "no voxel of the channel reaches the foreground threshold");
  return out;
}

core::Result<TiledBrainbowResult> tiled_brainbow_cpu(std::shared_ptr<const core::Volume> channel, const BrainbowParams& params,
                                                     const TiledBrainbowOptions& options, const TileProgress& progress) {
  auto engine = TiledBrainbow::create(std::move(channel), params, options);
  if (!engine) return engine.error();
  TiledBrainbow& tiles = **engine;
  const double per_tile = 1.0 / static_cast<double>(std::max<std::size_t>(voxels_of(tiles.tile_grid()), 1));
  const auto cancelled = [] { return core::make_error(core::ErrorCode::kCancelled, "Brainbow cancelled"); };
  while (auto tile = tiles.next_tile()) {
    auto input = tiles.read_tile(*tile);
    if (!input) return input.error();
    if (input->empty()) {  // its box holds no foreground after all
      if (auto s = tiles.add(*input, LabelVolume()); !s) return s.error();
      continue;
    }
    const glm::dvec3 spacing(1.0);  // the engine works in voxels
    auto job = BrainbowCpu::create(std::move(input->normalized), input->tile.size(), spacing, tiles.params());
    if (!job) return job.error();
    for (JobProgress p = job->progress(); !p.finished;) {
      p = job->step(10);
      if (progress && !progress(tiles.fraction() + per_tile * p.fraction())) return cancelled();
    }
    if (auto s = tiles.add(*input, job->take_labels()); !s) return s.error();
  }
  if (progress && !progress(1.0)) return cancelled();
  return tiles.finish();
}

}  // namespace fluocast::label
