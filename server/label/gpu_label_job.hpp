#pragma once
// Synthetic Brainbow and connected-component labeling as GL compute jobs (shaders/label/), run on
// the render thread in slices: create() uploads and allocates, each step() issues a bounded number
// of iterations (no CPU wait except where a convergence test reads one counter), read_labels()
// downloads the result. Cancelling is dropping the job. The arithmetic matches the CPU engine
// (brainbow.hpp) exactly except the measure's float rounding (exp on the GPU), which the GL tests
// bound; feeding the same measure gives identical IDs.
//
// GL thread only: every call, including destruction, must happen where the context is current.
#include <cstdint>
#include <span>
#include <vector>

#include "core/result.hpp"
#include "core/volume.hpp"
#include "gpu/gl_objects.hpp"
#include "gpu/shader_library.hpp"
#include "label/brainbow.hpp"
#include "label/id_shuffle.hpp"
#include "label/label_volume.hpp"

namespace fluocast::label {

// GPU memory a Brainbow job of a `dims` volume allocates (intensity, two ID buffers, measure,
// size counts, and the gradient texture when a pass uses the cell measure), for budget checks.
std::uint64_t brainbow_gpu_bytes(glm::ivec3 dims, const BrainbowParams& params);

class GpuLabelJob {
 public:
  // Brainbow of a scalar volume (SPEC §7).
  static core::Result<GpuLabelJob> create_brainbow(gpu::ShaderLibrary& shaders, const core::Volume& volume,
                                                   BrainbowParams params);
  // The same on intensities already normalized (a tile of a larger channel, normalized by the
  // channel's scale rather than the tile's maximum).
  static core::Result<GpuLabelJob> create_brainbow(gpu::ShaderLibrary& shaders, std::span<const float> normalized,
                                                   glm::ivec3 dims, glm::dvec3 spacing_um, BrainbowParams params);
  // 26-connected components of the nonzero voxels of mask by ID propagation with shuffled IDs
  // (§5.2.1: "it converges to the labeled connected components of the mask"). Stops when an
  // 8-iteration window changes nothing; max_iterations = 0 means voxel_count (always enough).
  static core::Result<GpuLabelJob> create_components(gpu::ShaderLibrary& shaders, const LabelVolume& mask,
                                                     int max_iterations = 0);

  GpuLabelJob(GpuLabelJob&&) noexcept = default;
  GpuLabelJob& operator=(GpuLabelJob&&) noexcept = default;
  ~GpuLabelJob() = default;

  core::Result<JobProgress> step(int max_iterations);
  JobProgress progress() const;
  // Current IDs (raw shuffled IDs for Brainbow; for components call compact_ids() to get 1..K).
  core::Result<LabelVolume> read_labels() const;
  // The measure of the current pass (empty before the first step); for the twin tests.
  core::Result<std::vector<float>> read_measure() const;

 private:
  GpuLabelJob(gpu::ShaderLibrary& shaders, ShuffleGrid grid, glm::dvec3 spacing, BrainbowParams params);
  core::Status allocate(bool need_intensity);
  core::Status begin_pass();
  core::Status dispatch(const gpu::ShaderProgram& program) const;
  core::Status merge_once(const MergePass& pass);
  core::Status strip_marks();
  core::Status mark_large(std::uint64_t size_limit);

  gpu::ShaderLibrary* shaders_;
  ShuffleGrid grid_;
  glm::dvec3 spacing_;
  BrainbowParams params_;
  bool components_mode_ = false;
  int components_limit_ = 0;
  bool converged_ = false;

  gpu::Texture intensity_;   // R32F normalized (Brainbow) — or the R32UI mask (components)
  gpu::Texture ids_[2];      // R32UI ping-pong
  gpu::Texture measure_;     // R32F
  gpu::Texture gradient_;    // RGBA32F, cell measure only
  gpu::Buffer counts_;       // uint per voxel (sizes by origin voxel)
  gpu::Buffer changed_;      // one uint
  int current_ = 0;          // which ids_ holds the latest IDs

  std::size_t pass_ = 0;
  int pass_iteration_ = 0;
  int since_recount_ = 0;
  int done_ = 0;
  int total_ = 0;
  bool pass_ready_ = false;
  bool measure_valid_ = false;
};

// Runs a components job to convergence and returns IDs 1..K in raster order of first voxel (the
// same volume as connected_components(mask, Connectivity::k26)).
core::Result<LabelVolume> gpu_connected_components(gpu::ShaderLibrary& shaders, const LabelVolume& mask,
                                                   int* iterations_used = nullptr);

}  // namespace fluocast::label
