#include "render/default_scene.hpp"

#include <algorithm>

namespace fluocast::render {

glm::dvec3 dataset_extent_um(const core::DatasetInfo& info) { return glm::dvec3(info.dims) * info.voxel_size_um; }

core::ClipParams one_slice_clip(int axis, int index, glm::ivec3 dims) {
  core::ClipParams clip;
  axis = std::clamp(axis, 0, 2);
  const int n = std::max(dims[axis], 1);
  index = std::clamp(index, 0, n - 1);
  clip.low[axis] = static_cast<float>(index) / static_cast<float>(n);
  clip.high[axis] = static_cast<float>(index + 1) / static_cast<float>(n);
  return clip;
}

void align_clip_to_view(core::ClipParams& clip, const core::Camera& camera) {
  clip.rotation = glm::normalize(camera.orientation);
}

core::Scene make_default_scene(const core::DatasetInfo& info, double aspect, core::StandardView view,
                               core::Projection projection) {
  core::Scene scene;
  scene.channels.resize(static_cast<std::size_t>(info.channel_count));
  for (int c = 0; c < info.channel_count; ++c) {
    auto& params = scene.channels[static_cast<std::size_t>(c)];
    params.color = c < static_cast<int>(info.channels.size()) ? info.channels[static_cast<std::size_t>(c)].color
                                                              : core::default_channel_color(c, info.channel_count);
  }
  scene.view.camera = core::standard_camera(view, dataset_extent_um(info), aspect, projection);
  return scene;
}

}  // namespace fluocast::render
