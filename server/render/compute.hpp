#pragma once
// Compute work on the render thread (DESIGN.md "Threads"): paint strokes, Brainbow and other long
// GL jobs run there in slices, interleaved with frames, so views stay interactive while a job runs.
//
// A ComputeJob is a slice function called repeatedly on the render thread, between frames, until
// it returns true (finished) or an error; each call should do a bounded amount of GPU work (tens
// of ms). Jobs of one key run one at a time in submission order; keys take turns. What a job
// keeps between slices and between jobs (masks, label volumes, engines) lives in the key's
// resources, which the render thread destroys — with the GL context current — when the key is
// forgotten or the thread stops. Overlays a job publishes per channel are for the ray caster to
// draw over that key's frames; any slice of a key makes its next frame a fresh render.
//
// This header carries GL types: only code that runs on the render thread (render/, segment/,
// label/) includes it. Sessions hold the type-erased jobs built by those modules.
#include <cstdint>
#include <memory>
#include <string_view>
#include <vector>

#include "core/dataset.hpp"
#include "core/result.hpp"
#include "gpu/gl_objects.hpp"
#include "gpu/shader_library.hpp"
#include "render/render_thread.hpp"

namespace fluocast::render {

class HostLabelIds;  // render/host_label_ids.hpp

// Something a key keeps on the render thread across slices and jobs.
class GpuResource {
 public:
  virtual ~GpuResource() = default;
};

// What the ray caster draws over one channel of one key's frames.
struct ChannelOverlay {
  GLuint selection_mask = 0;  // R8 unorm, same dims as the channel; >= 0.5 = selected; 0 = none
  // The selection of a channel drawn in bricks (issue #9): the host mask (u8, the channel's dims),
  // immutable once published (every change publishes a new volume). The bricked renderer uploads
  // its bricks with the channel's brick layout into the same budgeted cache; null = none.
  std::shared_ptr<const core::Volume> selection_bricks;
  GLuint labels = 0;          // R32UI label IDs, same dims as the channel; 0 = none
  GLuint label_colors = 0;    // GL_TEXTURE_BUFFER texture, one RGBA8 colour per label ID (label::LabelTextures)
  std::uint32_t highlighted_label = 0;  // 0 = none
  bool label_mip_shaded = false;        // labels in MIP mode: shaded by the gradient at the maximum
  // The labels of a channel drawn in bricks (issue #9): host IDs of the channel's dims (dense, or
  // only the 32³ bricks holding labels; 0 = background), immutable once published, coloured by
  // label_colors. The bricked renderer uploads them in bricks of the channel's layout into the
  // same budgeted cache; null = none.
  std::shared_ptr<const HostLabelIds> label_bricks;
  bool empty() const { return selection_mask == 0 && !selection_bricks && labels == 0 && !label_bricks; }
};

class ComputeContext {
 public:
  virtual ~ComputeContext() = default;
  virtual std::uint64_t key() const = 0;
  virtual gpu::ShaderLibrary& shaders() = 0;
  // The renderer's 3D texture of `channel` of `timepoint` (uploaded now if it is not resident).
  // Valid during this slice only: the cache may evict it before the next one.
  virtual core::Result<GLuint> channel_texture(const std::shared_ptr<const core::Timepoint>& timepoint,
                                               int channel) = 0;
  // Whether frames of `timepoint` are drawn in bricks (over the texture limit or the GPU budget, or
  // bricks forced): such volumes get no whole channel texture; compute jobs work on sub-boxes.
  virtual bool bricked(const core::Timepoint& timepoint) const = 0;
  // Reserves `bytes` of the GPU budget for this key's own textures (a stroke's working box),
  // replacing its previous reservation (0 releases it): cached bricks and textures are evicted to
  // make room and frames stay within the rest. Reservations of all keys may hold at most half of
  // the budget (frames keep the other half); beyond that kResourceExhausted. No budget = granted.
  virtual core::Status reserve_gpu_bytes(std::size_t bytes) = 0;
  // The key's resource named `name`, or null.
  virtual GpuResource* resource(std::string_view name) = 0;
  // Stores (or replaces, destroying the old one) the key's resource `name`; null erases it.
  virtual void put_resource(std::string_view name, std::unique_ptr<GpuResource> resource) = 0;
  // Publishes what the ray caster draws over `channel` for this key (an empty overlay clears it).
  // Its textures must stay alive (owned by a resource) until it is replaced or cleared.
  virtual void set_overlay(int channel, const ChannelOverlay& overlay) = 0;
  // What is published for `channel` now (empty when nothing), so a job changes only its part.
  virtual ChannelOverlay overlay(int channel) const = 0;
  // Renders `scene` of `timepoint` at width x height without overlays and returns the view image
  // after every 2D tone pass (layer, group, view) as premultiplied RGBA floats, rows bottom-up,
  // before the background and the shading/shadow overlays. Synchronous (it reads back): for
  // one-off uses such as a stroke's tone-mapping weight map (segment/weight_map.hpp), not per frame.
  virtual core::Status render_view_image(const std::shared_ptr<const core::Timepoint>& timepoint,
                                         const core::Scene& scene, int width, int height,
                                         std::vector<float>& rgba) = 0;
};

}  // namespace fluocast::render
