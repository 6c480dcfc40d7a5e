#include "segment/mask_history.hpp"

namespace fluocast::segment {

core::Result<MaskHistory::Snapshot> MaskHistory::encode(const core::Volume& mask) {
  if (mask.type() != core::DataType::kU8 || mask.voxel_count() == 0) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "mask must be a non-empty u8 volume");
  }
  Snapshot s;
  s.dims = mask.dims();
  s.spacing = mask.spacing_um();
  const auto v = mask.as<const std::uint8_t>();
  std::size_t i = 0;
  while (i < v.size()) {
    const std::uint8_t value = v[i];
    std::size_t run = 1;
    while (run < 256 && i + run < v.size() && v[i + run] == value) ++run;
    s.runs.push_back(static_cast<std::uint8_t>(run - 1));
    s.runs.push_back(value);
    i += run;
  }
  s.runs.shrink_to_fit();
  return s;
}

core::Volume MaskHistory::decode(const Snapshot& s) {
  core::Volume out(s.dims, core::DataType::kU8, s.spacing);
  auto v = out.as<std::uint8_t>();
  std::size_t i = 0;
  for (std::size_t r = 0; r + 1 < s.runs.size(); r += 2) {
    const std::size_t run = static_cast<std::size_t>(s.runs[r]) + 1;
    for (std::size_t k = 0; k < run && i < v.size(); ++k) v[i++] = s.runs[r + 1];
  }
  out.compute_range();
  return out;
}

std::size_t MaskHistory::bytes() const {
  std::size_t total = 0;
  for (const auto& s : undo_) total += s.runs.size();
  for (const auto& s : redo_) total += s.runs.size();
  return total;
}

void MaskHistory::trim() {
  while (!undo_.empty() && (undo_.size() > limits_.max_steps || bytes() > limits_.max_bytes)) undo_.pop_front();
}

core::Status MaskHistory::record(const core::Volume& mask_before) {
  auto s = encode(mask_before);
  if (!s) return s.error();
  undo_.push_back(std::move(*s));
  redo_.clear();
  trim();
  return {};
}

core::Result<core::Volume> MaskHistory::undo(const core::Volume& current) {
  if (undo_.empty()) return core::make_error(core::ErrorCode::kNotFound, "nothing to undo");
  auto now = encode(current);
  if (!now) return now.error();
  core::Volume restored = decode(undo_.back());
  undo_.pop_back();
  redo_.push_back(std::move(*now));
  return restored;
}

core::Result<core::Volume> MaskHistory::redo(const core::Volume& current) {
  if (redo_.empty()) return core::make_error(core::ErrorCode::kNotFound, "nothing to redo");
  auto now = encode(current);
  if (!now) return now.error();
  core::Volume restored = decode(redo_.back());
  redo_.pop_back();
  undo_.push_back(std::move(*now));
  trim();
  return restored;
}

}  // namespace fluocast::segment
