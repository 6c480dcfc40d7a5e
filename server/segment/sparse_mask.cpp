#include "segment/sparse_mask.hpp"

#include <algorithm>
#include <cstring>
#include <unordered_set>

#include <glm/common.hpp>

namespace fluocast::segment {

namespace {

constexpr std::size_t kBrickVoxels = static_cast<std::size_t>(kSparseBrick) * kSparseBrick * kSparseBrick;

std::size_t brick_offset(glm::ivec3 local) {
  return (static_cast<std::size_t>(local.z) * kSparseBrick + static_cast<std::size_t>(local.y)) * kSparseBrick +
         static_cast<std::size_t>(local.x);
}

void add_sums(MaskSums& into, const MaskSums& s) {
  into.selected += s.selected;
  into.nonzero += s.nonzero;
  into.value_sum += s.value_sum;
  into.intensity_sum += s.intensity_sum;
  if (s.selected > 0) {
    into.lo = glm::min(into.lo, s.lo);
    into.hi = glm::max(into.hi, s.hi);
  }
}

// The brick grid cells a box [lo, lo + size) of voxels overlaps.
void brick_span(glm::ivec3 lo, glm::ivec3 size, glm::ivec3& first, glm::ivec3& last) {
  first = lo / kSparseBrick;
  last = (lo + size - 1) / kSparseBrick;
}

}  // namespace

SparseMask::SparseMask(glm::ivec3 dims, glm::dvec3 spacing_um)
    : dims_(dims), spacing_um_(spacing_um), grid_((dims + (kSparseBrick - 1)) / kSparseBrick) {}

glm::ivec3 SparseMask::origin_of(std::uint32_t index) const {
  const int i = static_cast<int>(index);
  return glm::ivec3(i % grid_.x, (i / grid_.x) % grid_.y, i / (grid_.x * grid_.y)) * kSparseBrick;
}

const SparseMask::Brick* SparseMask::find(std::uint32_t index) const {
  auto it = std::lower_bound(bricks_.begin(), bricks_.end(), index,
                             [](const Entry& e, std::uint32_t i) { return e.first < i; });
  return it != bricks_.end() && it->first == index ? it->second.get() : nullptr;
}

core::Status SparseMask::read_box(glm::ivec3 origin, glm::ivec3 size, std::span<std::byte> out) const {
  if (glm::any(glm::lessThan(origin, glm::ivec3(0))) || glm::any(glm::lessThanEqual(size, glm::ivec3(0))) ||
      glm::any(glm::greaterThan(origin + size, dims_))) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "box outside the mask");
  }
  const std::size_t row = static_cast<std::size_t>(size.x);
  if (out.size() != row * static_cast<std::size_t>(size.y) * static_cast<std::size_t>(size.z)) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "box buffer size mismatch");
  }
  std::memset(out.data(), 0, out.size());
  glm::ivec3 first, last;
  brick_span(origin, size, first, last);
  for (int bz = first.z; bz <= last.z; ++bz)
    for (int by = first.y; by <= last.y; ++by)
      for (int bx = first.x; bx <= last.x; ++bx) {
        const Brick* brick = find(index_of({bx, by, bz}));
        if (brick == nullptr) continue;
        const glm::ivec3 b0 = glm::ivec3(bx, by, bz) * kSparseBrick;
        const glm::ivec3 lo = glm::max(origin, b0);
        const glm::ivec3 hi = glm::min(origin + size, b0 + kSparseBrick);
        const auto n = static_cast<std::size_t>(hi.x - lo.x);
        for (int z = lo.z; z < hi.z; ++z)
          for (int y = lo.y; y < hi.y; ++y) {
            const std::uint8_t* src = brick->voxels.data() + brick_offset({lo.x - b0.x, y - b0.y, z - b0.z});
            std::byte* dst = out.data() + ((static_cast<std::size_t>(z - origin.z) * size.y + (y - origin.y)) * row +
                                           static_cast<std::size_t>(lo.x - origin.x));
            std::memcpy(dst, src, n);
          }
      }
  return {};
}

std::optional<std::array<double, 2>> SparseMask::known_range(glm::ivec3 origin, glm::ivec3 size) const {
  origin = glm::clamp(origin, glm::ivec3(0), dims_);
  const glm::ivec3 end = glm::clamp(origin + size, glm::ivec3(0), dims_);
  if (glm::any(glm::lessThanEqual(end, origin))) return std::array<double, 2>{0.0, 0.0};
  glm::ivec3 first, last;
  brick_span(origin, end - origin, first, last);
  int lo_value = 255, hi_value = 0;
  bool any_zero = false;
  for (int bz = first.z; bz <= last.z; ++bz)
    for (int by = first.y; by <= last.y; ++by)
      for (int bx = first.x; bx <= last.x; ++bx) {
        const Brick* brick = find(index_of({bx, by, bz}));
        if (brick == nullptr) {
          any_zero = true;
          continue;
        }
        const glm::ivec3 b0 = glm::ivec3(bx, by, bz) * kSparseBrick;
        const glm::ivec3 lo = glm::max(origin, b0);
        const glm::ivec3 hi = glm::min(end, b0 + kSparseBrick);
        for (int z = lo.z; z < hi.z; ++z)
          for (int y = lo.y; y < hi.y; ++y) {
            const std::uint8_t* v = brick->voxels.data() + brick_offset({lo.x - b0.x, y - b0.y, z - b0.z});
            for (int x = 0; x < hi.x - lo.x; ++x) {
              lo_value = std::min<int>(lo_value, v[x]);
              hi_value = std::max<int>(hi_value, v[x]);
            }
          }
      }
  if (any_zero) lo_value = 0;
  if (hi_value < lo_value) hi_value = lo_value;
  return std::array<double, 2>{static_cast<double>(lo_value), static_cast<double>(hi_value)};
}

core::Result<std::shared_ptr<const SparseMask>> SparseMask::with_region(const core::Volume& box,
                                                                         const core::Volume* channel_box,
                                                                         glm::ivec3 box_lo, glm::ivec3 lo,
                                                                         glm::ivec3 size, bool clear_outside) const {
  const glm::ivec3 hi = lo + size;
  bool aligned = true;
  for (int a = 0; a < 3; ++a) aligned = aligned && lo[a] % kSparseBrick == 0 && (hi[a] % kSparseBrick == 0 || hi[a] == dims_[a]);
  if (box.type() != core::DataType::kU8 || !aligned || glm::any(glm::lessThan(lo, box_lo)) ||
      glm::any(glm::greaterThan(hi, box_lo + box.dims())) || glm::any(glm::greaterThan(hi, dims_)) ||
      glm::any(glm::lessThanEqual(size, glm::ivec3(0)))) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "the region does not fit the sparse mask's bricks");
  }
  if (channel_box != nullptr && channel_box->dims() != box.dims()) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "mask and channel boxes differ");
  }
  auto next = std::make_shared<SparseMask>(dims_, spacing_um_);
  std::vector<Entry> written;
  const glm::ivec3 first = lo / kSparseBrick;
  const glm::ivec3 last = (hi - 1) / kSparseBrick;
  const auto values = box.as<const std::uint8_t>();
  for (int bz = first.z; bz <= last.z; ++bz)
    for (int by = first.y; by <= last.y; ++by)
      for (int bx = first.x; bx <= last.x; ++bx) {
        const glm::ivec3 b0 = glm::ivec3(bx, by, bz) * kSparseBrick;
        const glm::ivec3 b1 = glm::min(b0 + kSparseBrick, dims_);
        const glm::ivec3 local_lo = b0 - box_lo;
        const glm::ivec3 extent = b1 - b0;
        MaskSums sums = sum_mask_region(box, channel_box, local_lo, extent);
        if (sums.nonzero == 0) continue;  // all zero: not kept
        if (sums.selected > 0) {
          sums.lo += box_lo;
          sums.hi += box_lo;
        }
        auto brick = std::make_shared<Brick>();
        brick->voxels.assign(kBrickVoxels, 0);
        for (int z = 0; z < extent.z; ++z)
          for (int y = 0; y < extent.y; ++y) {
            const std::size_t src = box.index(local_lo.x, local_lo.y + y, local_lo.z + z);
            std::copy_n(values.begin() + static_cast<std::ptrdiff_t>(src), extent.x,
                        brick->voxels.begin() + static_cast<std::ptrdiff_t>(brick_offset({0, y, z})));
          }
        brick->sums = sums;
        written.emplace_back(index_of({bx, by, bz}), std::move(brick));
      }
  std::sort(written.begin(), written.end(), [](const Entry& a, const Entry& b) { return a.first < b.first; });
  const auto in_region = [&](std::uint32_t index) {
    const glm::ivec3 b = origin_of(index) / kSparseBrick;
    return glm::all(glm::greaterThanEqual(b, first)) && glm::all(glm::lessThanEqual(b, last));
  };
  // Merge: the region's bricks replace this mask's there; outside, kept unless cleared.
  next->bricks_.reserve(written.size() + (clear_outside ? 0 : bricks_.size()));
  auto w = written.begin();
  for (const Entry& e : bricks_) {
    while (w != written.end() && w->first < e.first) next->bricks_.push_back(std::move(*w++));
    if (in_region(e.first) || clear_outside) continue;
    next->bricks_.push_back(e);
  }
  while (w != written.end()) next->bricks_.push_back(std::move(*w++));
  return std::shared_ptr<const SparseMask>(std::move(next));
}

core::Result<std::shared_ptr<const SparseMask>> SparseMask::from_bricks(glm::ivec3 dims, glm::dvec3 spacing_um,
                                                                         std::vector<Entry> bricks) {
  if (glm::any(glm::lessThanEqual(dims, glm::ivec3(0)))) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "the mask's dimensions are not positive");
  }
  auto mask = std::make_shared<SparseMask>(dims, spacing_um);
  std::uint64_t previous = 0;
  bool first = true;
  for (const Entry& e : bricks) {
    if (e.first >= mask->brick_count() || (!first && e.first <= previous)) {
      return core::make_error(core::ErrorCode::kInvalidArgument, "the mask's bricks are out of order or outside its grid");
    }
    if (!e.second || e.second->voxels.size() != kBrickVoxels) {
      return core::make_error(core::ErrorCode::kInvalidArgument, "a brick of the mask has the wrong size");
    }
    // Voxels past the volume's end must be zero (read_box and the sums rely on it).
    const glm::ivec3 extent = glm::min(mask->origin_of(e.first) + kSparseBrick, dims) - mask->origin_of(e.first);
    if (extent != glm::ivec3(kSparseBrick)) {
      for (int z = 0; z < kSparseBrick; ++z)
        for (int y = 0; y < kSparseBrick; ++y)
          for (int x = 0; x < kSparseBrick; ++x) {
            if ((x >= extent.x || y >= extent.y || z >= extent.z) && e.second->voxels[brick_offset({x, y, z})] != 0) {
              return core::make_error(core::ErrorCode::kInvalidArgument, "a brick of the mask has voxels outside the volume");
            }
          }
    }
    previous = e.first;
    first = false;
  }
  mask->bricks_ = std::move(bricks);
  return std::shared_ptr<const SparseMask>(std::move(mask));
}

std::size_t SparseMask::bytes() const { return bricks_.size() * (brick_bytes() + kSparseEntryBytes); }

std::shared_ptr<const SparseMask> SparseMask::cleared() const { return std::make_shared<SparseMask>(dims_, spacing_um_); }

std::shared_ptr<const SparseMask> SparseMask::with_spacing(glm::dvec3 spacing_um) const {
  auto out = std::make_shared<SparseMask>(dims_, spacing_um);
  out->bricks_ = bricks_;
  return out;
}

MaskStats SparseMask::stats() const {
  MaskSums total;
  for (const auto& entry : bricks_) add_sums(total, entry.second->sums);
  return stats_from_sums(total, spacing_um_);
}

std::size_t SparseMask::count_changed(const SparseMask& other) const {
  std::size_t changed = 0;
  auto a = bricks_.begin();
  auto b = other.bricks_.begin();
  const auto nonzero = [](const Brick& brick) { return brick.sums.nonzero; };
  while (a != bricks_.end() || b != other.bricks_.end()) {
    if (b == other.bricks_.end() || (a != bricks_.end() && a->first < b->first)) {
      changed += nonzero(*a->second);
      ++a;
    } else if (a == bricks_.end() || b->first < a->first) {
      changed += nonzero(*b->second);
      ++b;
    } else {
      if (a->second != b->second) {
        const auto& x = a->second->voxels;
        const auto& y = b->second->voxels;
        for (std::size_t i = 0; i < kBrickVoxels; ++i) changed += x[i] != y[i] ? 1 : 0;
      }
      ++a;
      ++b;
    }
  }
  return changed;
}

void SparseMaskHistory::record(std::shared_ptr<const SparseMask> before) {
  undo_.push_back(std::move(before));
  redo_.clear();
}

core::Result<std::shared_ptr<const SparseMask>> SparseMaskHistory::undo(std::shared_ptr<const SparseMask> current) {
  if (undo_.empty()) return core::make_error(core::ErrorCode::kNotFound, "nothing to undo");
  auto restored = std::move(undo_.back());
  undo_.pop_back();
  redo_.push_back(std::move(current));
  return restored;
}

core::Result<std::shared_ptr<const SparseMask>> SparseMaskHistory::redo(std::shared_ptr<const SparseMask> current) {
  if (redo_.empty()) return core::make_error(core::ErrorCode::kNotFound, "nothing to redo");
  auto restored = std::move(redo_.back());
  redo_.pop_back();
  undo_.push_back(std::move(current));
  return restored;
}

std::size_t SparseMaskHistory::bytes(const SparseMask& current) const {
  std::vector<const SparseMask*> all{&current};
  for (const auto& v : undo_) all.push_back(v.get());
  for (const auto& v : redo_) all.push_back(v.get());
  return distinct_bytes(all);
}

void SparseMaskHistory::trim(const SparseMask& current, std::size_t max_bytes) {
  while (undo_.size() > max_steps_) undo_.erase(undo_.begin());
  // Redo steps go first (the furthest from the current version), then the oldest undo steps.
  while (!redo_.empty() && bytes(current) > max_bytes) redo_.erase(redo_.begin());
  while (!undo_.empty() && bytes(current) > max_bytes) undo_.erase(undo_.begin());
}

core::Result<std::shared_ptr<const SparseMask>> sparse_from_dense(const core::Volume& mask, const core::Volume& channel) {
  if (mask.type() != core::DataType::kU8 || mask.is_streamed() || mask.dims() != channel.dims()) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "mask must be u8 with the channel's dimensions");
  }
  std::shared_ptr<const SparseMask> out = std::make_shared<SparseMask>(mask.dims(), channel.spacing_um());
  const glm::ivec3 dims = mask.dims();
  const glm::ivec3 grid = (dims + (kSparseBrick - 1)) / kSparseBrick;
  for (int bz = 0; bz < grid.z; ++bz)
    for (int by = 0; by < grid.y; ++by)
      for (int bx = 0; bx < grid.x; ++bx) {
        const glm::ivec3 lo = glm::ivec3(bx, by, bz) * kSparseBrick;
        const glm::ivec3 size = glm::min(lo + kSparseBrick, dims) - lo;
        if (sum_mask_region(mask, nullptr, lo, size).nonzero == 0) continue;
        core::Volume box(size, core::DataType::kU8, mask.spacing_um());
        if (auto s = mask.read_box(lo, size, box.bytes()); !s) return s.error();
        core::Volume channel_box(size, channel.type(), channel.spacing_um());
        if (auto s = channel.read_box(lo, size, channel_box.bytes()); !s) return s.error();
        channel_box.set_significant_bits(channel.significant_bits());
        channel_box.set_range(channel.min_value(), channel.max_value());
        auto next = out->with_region(box, &channel_box, lo, lo, size, false);
        if (!next) return next.error();
        out = std::move(*next);
      }
  return out;
}

core::Volume dense_of(const SparseMask& mask) {
  core::Volume out(mask.dims(), core::DataType::kU8, mask.spacing_um());
  (void)mask.read_box(glm::ivec3(0), mask.dims(), out.bytes());  // the whole grid: cannot fail
  out.compute_range();
  return out;
}

std::shared_ptr<const core::Volume> sparse_mask_volume(std::shared_ptr<const SparseMask> mask) {
  const glm::ivec3 dims = mask->dims();
  const glm::dvec3 spacing = mask->spacing_um();
  auto volume = std::make_shared<core::Volume>(core::Volume::streamed(dims, core::DataType::kU8, spacing, std::move(mask)));
  volume->set_range(0.0, 255.0);
  return volume;
}

const SparseMask* sparse_mask_of(const core::Volume& volume) {
  return dynamic_cast<const SparseMask*>(volume.source().get());
}

std::size_t distinct_bytes(const std::vector<const SparseMask*>& versions) {
  std::unordered_set<const void*> seen;
  std::size_t entries = 0;
  for (const SparseMask* v : versions) {
    if (v == nullptr) continue;
    entries += v->allocated_bricks();
    v->for_each_pointer([&](const void* p) { seen.insert(p); });
  }
  // Each version's index entry counts; each distinct brick counts once.
  return seen.size() * SparseMask::brick_bytes() + entries * kSparseEntryBytes;
}

}  // namespace fluocast::segment
