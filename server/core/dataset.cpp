#include "core/dataset.hpp"

#include <string>

namespace fluocast::core {

std::uint64_t DatasetInfo::bytes_per_timepoint() const {
  return static_cast<std::uint64_t>(dims.x) * dims.y * dims.z * static_cast<std::uint64_t>(channel_count) *
         bytes_per_voxel(type);
}

namespace {
class InMemorySource final : public TimepointSource {
 public:
  explicit InMemorySource(std::vector<std::shared_ptr<const Timepoint>> tps) : tps_(std::move(tps)) {}
  Result<std::shared_ptr<const Timepoint>> read(int t) override {
    if (t < 0 || t >= static_cast<int>(tps_.size())) {
      return make_error(ErrorCode::kNotFound, "timepoint " + std::to_string(t) + " does not exist");
    }
    return tps_[static_cast<std::size_t>(t)];
  }

 private:
  std::vector<std::shared_ptr<const Timepoint>> tps_;
};
}  // namespace

Dataset::Dataset(DatasetInfo info, std::unique_ptr<TimepointSource> source)
    : info_(std::move(info)), source_(std::move(source)) {}

std::shared_ptr<Dataset> Dataset::from_timepoints(DatasetInfo info, std::vector<std::shared_ptr<const Timepoint>> tps) {
  info.timepoint_count = static_cast<int>(tps.size());
  return std::make_shared<Dataset>(std::move(info), std::make_unique<InMemorySource>(std::move(tps)));
}

Result<std::shared_ptr<const Timepoint>> Dataset::timepoint(int t) {
  if (t < 0 || t >= info_.timepoint_count) {
    return make_error(ErrorCode::kInvalidArgument, "timepoint " + std::to_string(t) + " is outside 0.." +
                                                       std::to_string(info_.timepoint_count - 1));
  }
  {
    std::lock_guard lock(mutex_);
    if (last_ && last_->index == t) return last_;
  }
  auto loaded = source_->read(t);
  if (!loaded) return loaded.error();
  std::lock_guard lock(mutex_);
  last_ = loaded.value();
  return last_;
}

glm::vec3 color_for_excitation(double nm) {
  if (nm < 440.0) return {0.0f, 0.0f, 1.0f};   // blue
  if (nm < 500.0) return {0.0f, 1.0f, 0.0f};   // green
  if (nm < 600.0) return {1.0f, 0.0f, 0.0f};   // red
  if (nm < 750.0) return {1.0f, 0.0f, 1.0f};   // far-red shown as magenta
  return {1.0f, 1.0f, 1.0f};
}

glm::vec3 default_channel_color(int channel_index, int channel_count) {
  if (channel_count <= 1) return {1.0f, 1.0f, 1.0f};
  switch (channel_index % 3) {
    case 0: return {1.0f, 0.0f, 0.0f};
    case 1: return {0.0f, 1.0f, 0.0f};
    default: return {0.0f, 0.0f, 1.0f};
  }
}

}  // namespace fluocast::core
