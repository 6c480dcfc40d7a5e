// One morphological diffusion iteration (eq. 4.8) over the listed bricks:
//   u' = u + g (δ(u) − u),  δ = max over the 26-neighbourhood and the voxel itself.
// g ∈ [0,1], so u' ∈ [u, δ]: the mask only grows and stays bounded. Default (Jacobi) reads one work
// mask and writes the other, which is deterministic and matches the CPU twin; IN_PLACE reads and
// writes one image (FluoRender's asynchronous update: converges at least as fast, order varies).
#include "segment/brick_common.glsl"

#ifdef IN_PLACE
layout(r8, binding = 0) uniform coherent image3D u_src;
#define u_dst u_src
#else
layout(r8, binding = 0) uniform readonly image3D u_src;
layout(r8, binding = 1) uniform writeonly image3D u_dst;
#endif
layout(r16, binding = 2) uniform readonly image3D u_stop;
// Voxels this iteration changed (convergence test): summed per work group first, so the global
// atomic is hit once per brick instead of once per voxel.
layout(std430, binding = 1) buffer Changed {
  uint u_changed;      // voxels
  uint u_bricks_run;   // bricks run (not skipped as settled)
};
shared uint group_changed;

// Settled-brick skipping (segment/select_bricks.comp.glsl): with u_skip_settled the work groups
// run only the listed unsettled bricks, and each records whether it changed for the next round.
layout(std430, binding = 3) writeonly buffer ChangedNow {
  uint u_changed_now[];
};
layout(std430, binding = 4) readonly buffer ActiveList {
  uint u_groups_x;
  uint u_groups_y;
  uint u_groups_z;
  uint u_active_count;
  uint u_active[];
};
uniform ivec3 u_grid;
uniform int u_skip_settled;

int brick_flag_index(ivec3 b) { return (b.z * u_grid.y + b.y) * u_grid.x + b.x; }

// The brick and a one-voxel halo, staged once per work group: 10³ loads instead of 27 per voxel.
shared float tile[1000];

int tile_index(ivec3 t) { return (t.z * 10 + t.y) * 10 + t.x; }

void main() {
  // The brick index is uniform across the group, so this return and the barriers are safe.
  int group = int(gl_WorkGroupID.y * gl_NumWorkGroups.x + gl_WorkGroupID.x);
  int brick = group;
  if (u_skip_settled != 0) {
    if (group >= int(u_active_count)) return;
    brick = int(u_active[group]);
  }
  if (brick >= u_brick_count) return;
  ivec3 origin = u_bricks[brick].xyz;
  ivec3 cell = origin / 8;
  if (gl_LocalInvocationIndex == 0u) {
    group_changed = 0u;
    atomicAdd(u_bricks_run, 1u);
  }
  for (uint i = gl_LocalInvocationIndex; i < 1000u; i += 512u) {
    ivec3 t = ivec3(int(i % 10u), int((i / 10u) % 10u), int(i / 100u));
    // Clamping repeats border voxels, which leaves the neighbourhood maximum unchanged.
    tile[i] = imageLoad(u_src, clamp(origin + t - 1, ivec3(0), u_dims - 1)).r;
  }
  memoryBarrierShared();
  barrier();

  ivec3 local = ivec3(gl_LocalInvocationID);
  ivec3 v = origin + local;
  if (all(lessThan(v, u_dims))) {
    float u = tile[tile_index(local + 1)];
    float g = imageLoad(u_stop, v).r;
    float next = u;
    if (g > 0.0 && u < 1.0) {
      float d = u;
      for (int z = 0; z < 3; ++z)
        for (int y = 0; y < 3; ++y)
          for (int x = 0; x < 3; ++x) d = max(d, tile[tile_index(local + ivec3(x, y, z))]);
      next = max(quantize_u8(min(u + g * (d - u), d)), u);
      if (floor(next * 255.0 + 0.5) != floor(u * 255.0 + 0.5)) atomicAdd(group_changed, 1u);
    }
#ifdef IN_PLACE
    if (next != u) imageStore(u_dst, v, vec4(next));
#else
    imageStore(u_dst, v, vec4(next));
#endif
  }
  memoryBarrierShared();
  barrier();
  if (gl_LocalInvocationIndex == 0u) {
    u_changed_now[brick_flag_index(cell)] = group_changed != 0u ? 1u : 0u;
    if (group_changed != 0u) atomicAdd(u_changed, group_changed);
  }
}
