#include "render/host_label_ids.hpp"

#include <algorithm>
#include <string>
#include <unordered_map>

#include <glm/common.hpp>

namespace fluocast::render {

namespace {

constexpr int kEdge = HostLabelIds::kBrickEdge;
constexpr std::size_t kBrickVoxels = static_cast<std::size_t>(kEdge) * kEdge * kEdge;

std::size_t voxel_count(glm::ivec3 d) {
  return static_cast<std::size_t>(d.x) * static_cast<std::size_t>(d.y) * static_cast<std::size_t>(d.z);
}

std::string size_text(std::size_t bytes) {
  return bytes >= (std::size_t{1} << 20) ? std::to_string(bytes >> 20) + " MiB" : std::to_string(bytes >> 10) + " KiB";
}

std::string dims_text(glm::ivec3 d) {
  return std::to_string(d.x) + "x" + std::to_string(d.y) + "x" + std::to_string(d.z);
}

}  // namespace

core::Result<std::shared_ptr<const HostLabelIds>> HostLabelIds::dense(
    std::shared_ptr<const std::vector<std::uint32_t>> ids, glm::ivec3 dims) {
  if (!ids || dims.x <= 0 || dims.y <= 0 || dims.z <= 0 || ids->size() != voxel_count(dims)) {
    return core::make_error(core::ErrorCode::kInvalidArgument,
                            "the label IDs do not hold " + dims_text(dims) + " voxels");
  }
  std::shared_ptr<HostLabelIds> out(new HostLabelIds());
  out->dims_ = dims;
  out->bytes_ = ids->size() * sizeof(std::uint32_t);
  out->dense_ = std::move(ids);
  return std::shared_ptr<const HostLabelIds>(std::move(out));
}

const HostLabelIds::Brick* HostLabelIds::brick_at(glm::ivec3 b) const {
  if (b.x < 0 || b.y < 0 || b.z < 0 || b.x >= grid_.x || b.y >= grid_.y || b.z >= grid_.z) return nullptr;
  const std::size_t g = (static_cast<std::size_t>(b.z) * static_cast<std::size_t>(grid_.y) + static_cast<std::size_t>(b.y)) *
                            static_cast<std::size_t>(grid_.x) + static_cast<std::size_t>(b.x);
  const std::int32_t s = slot_[g];
  return s < 0 ? nullptr : &bricks_[static_cast<std::size_t>(s)];
}

std::uint32_t HostLabelIds::at(glm::ivec3 v) const {
  if (v.x < 0 || v.y < 0 || v.z < 0 || v.x >= dims_.x || v.y >= dims_.y || v.z >= dims_.z) return 0;
  if (dense_) {
    return (*dense_)[(static_cast<std::size_t>(v.z) * static_cast<std::size_t>(dims_.y) + static_cast<std::size_t>(v.y)) *
                         static_cast<std::size_t>(dims_.x) + static_cast<std::size_t>(v.x)];
  }
  const Brick* brick = brick_at(v / kEdge);
  if (brick == nullptr) return 0;
  const glm::ivec3 l = v % kEdge;
  return brick->palette[brick->index[(static_cast<std::size_t>(l.z) * kEdge + static_cast<std::size_t>(l.y)) * kEdge +
                                     static_cast<std::size_t>(l.x)]];
}

template <typename Visit>
bool HostLabelIds::visit_stored_bricks(glm::ivec3 lo, glm::ivec3 hi, Visit&& visit) const {
  const glm::ivec3 b_lo = lo / kEdge;
  const glm::ivec3 b_hi = (hi - 1) / kEdge;
  for (int bz = b_lo.z; bz <= b_hi.z; ++bz)
    for (int by = b_lo.y; by <= b_hi.y; ++by)
      for (int bx = b_lo.x; bx <= b_hi.x; ++bx) {
        const Brick* brick = brick_at({bx, by, bz});
        if (brick == nullptr) continue;
        const glm::ivec3 origin = glm::ivec3(bx, by, bz) * kEdge;
        if (visit(*brick, origin, glm::max(lo, origin), glm::min(hi, origin + kEdge))) return true;
      }
  return false;
}

bool HostLabelIds::any_label(glm::ivec3 lo, glm::ivec3 hi) const {
  lo = glm::max(lo, glm::ivec3(0));
  hi = glm::min(hi, dims_);
  if (lo.x >= hi.x || lo.y >= hi.y || lo.z >= hi.z) return false;
  if (dense_) {
    const auto dx = static_cast<std::size_t>(dims_.x);
    const auto dy = static_cast<std::size_t>(dims_.y);
    for (int z = lo.z; z < hi.z; ++z)
      for (int y = lo.y; y < hi.y; ++y) {
        const auto row = dense_->begin() + static_cast<std::ptrdiff_t>((static_cast<std::size_t>(z) * dy + static_cast<std::size_t>(y)) * dx);
        if (std::any_of(row + lo.x, row + hi.x, [](std::uint32_t id) { return id != 0; })) return true;
      }
    return false;
  }
  return visit_stored_bricks(lo, hi, [](const Brick& brick, glm::ivec3 origin, glm::ivec3 l, glm::ivec3 h) {
    for (int z = l.z; z < h.z; ++z)
      for (int y = l.y; y < h.y; ++y) {
        const std::uint16_t* row = brick.index.data() +
                                   (static_cast<std::size_t>(z - origin.z) * kEdge + static_cast<std::size_t>(y - origin.y)) * kEdge;
        if (std::any_of(row + (l.x - origin.x), row + (h.x - origin.x), [](std::uint16_t i) { return i != 0; })) return true;
      }
    return false;
  });
}

void HostLabelIds::read_box(glm::ivec3 lo, glm::ivec3 size, std::span<std::uint32_t> out) const {
  const std::size_t sx = static_cast<std::size_t>(std::max(size.x, 0));
  const std::size_t sy = static_cast<std::size_t>(std::max(size.y, 0));
  const std::size_t total = sx * sy * static_cast<std::size_t>(std::max(size.z, 0));
  if (out.size() < total) return;
  std::fill(out.begin(), out.begin() + static_cast<std::ptrdiff_t>(total), 0u);
  const glm::ivec3 a = glm::max(lo, glm::ivec3(0));
  const glm::ivec3 b = glm::min(lo + size, dims_);
  if (a.x >= b.x || a.y >= b.y || a.z >= b.z) return;
  auto out_index = [&](int x, int y, int z) {
    return (static_cast<std::size_t>(z - lo.z) * sy + static_cast<std::size_t>(y - lo.y)) * sx + static_cast<std::size_t>(x - lo.x);
  };
  if (dense_) {
    const auto dx = static_cast<std::size_t>(dims_.x);
    const auto dy = static_cast<std::size_t>(dims_.y);
    for (int z = a.z; z < b.z; ++z)
      for (int y = a.y; y < b.y; ++y) {
        const std::uint32_t* row = dense_->data() + (static_cast<std::size_t>(z) * dy + static_cast<std::size_t>(y)) * dx;
        std::copy(row + a.x, row + b.x, out.begin() + static_cast<std::ptrdiff_t>(out_index(a.x, y, z)));
      }
    return;
  }
  visit_stored_bricks(a, b, [&](const Brick& brick, glm::ivec3 origin, glm::ivec3 l, glm::ivec3 h) {
    for (int z = l.z; z < h.z; ++z)
      for (int y = l.y; y < h.y; ++y) {
        const std::uint16_t* row = brick.index.data() +
                                   (static_cast<std::size_t>(z - origin.z) * kEdge + static_cast<std::size_t>(y - origin.y)) * kEdge;
        std::uint32_t* dst = out.data() + out_index(l.x, y, z);
        for (int x = l.x; x < h.x; ++x) *dst++ = brick.palette[row[x - origin.x]];
      }
    return false;  // every brick
  });
}

std::size_t HostLabelIds::host_bytes() const { return bytes_; }

SparseLabelIdsBuilder::SparseLabelIdsBuilder(glm::ivec3 dims, std::size_t max_bytes)
    : max_bytes_(max_bytes), ids_(new HostLabelIds()) {
  if (dims.x <= 0 || dims.y <= 0 || dims.z <= 0) {
    status_ = core::make_error(core::ErrorCode::kInvalidArgument, "label IDs need a volume of at least one voxel");
    return;
  }
  ids_->dims_ = dims;
  ids_->grid_ = (dims + kEdge - 1) / kEdge;
  ids_->slot_.assign(static_cast<std::size_t>(ids_->grid_.x) * static_cast<std::size_t>(ids_->grid_.y) *
                         static_cast<std::size_t>(ids_->grid_.z),
                     -1);
  ids_->bytes_ = ids_->slot_.size() * sizeof(std::int32_t);
  if (ids_->bytes_ > max_bytes_) {
    status_ = core::make_error(core::ErrorCode::kResourceExhausted,
                               "the label brick table of " + dims_text(dims) + " voxels needs more than " +
                                   size_text(max_bytes_));
  }
}

void SparseLabelIdsBuilder::add_brick(glm::ivec3 origin, std::span<const std::uint32_t> ids) {
  if (!status_) return;
  HostLabelIds& out = *ids_;
  const glm::ivec3 b = origin / kEdge;
  if (origin.x % kEdge != 0 || origin.y % kEdge != 0 || origin.z % kEdge != 0 || b.x < 0 || b.y < 0 || b.z < 0 ||
      b.x >= out.grid_.x || b.y >= out.grid_.y || b.z >= out.grid_.z || ids.size() != kBrickVoxels) {
    status_ = core::make_error(core::ErrorCode::kInvalidArgument, "a label brick lies off the volume's brick grid");
    return;
  }
  const std::size_t g = (static_cast<std::size_t>(b.z) * static_cast<std::size_t>(out.grid_.y) + static_cast<std::size_t>(b.y)) *
                            static_cast<std::size_t>(out.grid_.x) + static_cast<std::size_t>(b.x);
  if (out.slot_[g] >= 0) {
    status_ = core::make_error(core::ErrorCode::kInvalidArgument, "a label brick was given twice");
    return;
  }
  if (std::all_of(ids.begin(), ids.end(), [](std::uint32_t id) { return id == 0; })) return;  // nothing to draw
  HostLabelIds::Brick brick;
  brick.palette.push_back(0);
  brick.index.resize(kBrickVoxels);
  // A brick holds at most 32768 distinct IDs, so 16-bit indices always suffice.
  std::unordered_map<std::uint32_t, std::uint16_t> local;
  std::uint32_t last_id = 0;
  std::uint16_t last_index = 0;
  for (std::size_t i = 0; i < kBrickVoxels; ++i) {
    const std::uint32_t id = ids[i];
    if (id == 0) {
      brick.index[i] = 0;
      continue;
    }
    if (id != last_id) {
      auto [it, inserted] = local.try_emplace(id, static_cast<std::uint16_t>(brick.palette.size()));
      if (inserted) brick.palette.push_back(id);
      last_id = id;
      last_index = it->second;
    }
    brick.index[i] = last_index;
  }
  const std::size_t bytes = brick.index.size() * sizeof(std::uint16_t) + brick.palette.size() * sizeof(std::uint32_t);
  if (out.bytes_ + bytes > max_bytes_) {
    status_ = core::make_error(core::ErrorCode::kResourceExhausted,
                               "the labels of this selection need more than " + size_text(max_bytes_) +
                                   " on the host; select a smaller region");
    return;
  }
  out.bytes_ += bytes;
  out.slot_[g] = static_cast<std::int32_t>(out.bricks_.size());
  out.bricks_.push_back(std::move(brick));
}

core::Result<std::shared_ptr<const HostLabelIds>> SparseLabelIdsBuilder::finish() {
  if (!status_) return status_.error();
  if (!ids_) return core::make_error(core::ErrorCode::kInvalidArgument, "the label builder was finished already");
  return std::shared_ptr<const HostLabelIds>(std::move(ids_));
}

}  // namespace fluocast::render
