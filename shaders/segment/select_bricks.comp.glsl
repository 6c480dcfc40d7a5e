// Settled-brick skipping, before each diffusion iteration: list the stroke's bricks that may still
// change, i.e. whose 3×3×3 brick neighbourhood changed in the previous iteration. Every other
// brick would compute exactly what it holds already (its input is unchanged, and under Jacobi both
// work masks hold last iteration's output there), so it is not dispatched at all.
// Pass 1 (default): one invocation per listed brick appends the unsettled ones.
// Pass 2 (FINALIZE): one invocation turns the count into indirect dispatch arguments.
layout(std430, binding = 0) readonly buffer BrickList {
  ivec4 u_bricks[];
};
// Indirect dispatch arguments first (glDispatchComputeIndirect reads offset 0), then the list.
layout(std430, binding = 4) buffer ActiveList {
  uint u_groups_x;
  uint u_groups_y;
  uint u_groups_z;
  uint u_active_count;
  uint u_active[];
};

#ifdef FINALIZE
layout(local_size_x = 1) in;
const uint kRow = 65535u;  // the dispatch size GL guarantees per dimension
void main() {
  uint n = u_active_count;
  u_groups_x = min(n, kRow);
  u_groups_y = (n + kRow - 1u) / kRow;
  u_groups_z = 1u;
}
#else
layout(local_size_x = 64) in;
layout(std430, binding = 2) readonly buffer ChangedBefore {
  uint u_changed_before[];
};
uniform int u_brick_count;
uniform ivec3 u_grid;

void main() {
  uint i = gl_GlobalInvocationID.x;
  if (i >= uint(u_brick_count)) return;
  ivec3 cell = u_bricks[i].xyz / 8;
  ivec3 lo = max(cell - 1, ivec3(0));
  ivec3 hi = min(cell + 1, u_grid - 1);
  for (int z = lo.z; z <= hi.z; ++z)
    for (int y = lo.y; y <= hi.y; ++y)
      for (int x = lo.x; x <= hi.x; ++x) {
        if (u_changed_before[(z * u_grid.y + y) * u_grid.x + x] != 0u) {
          u_active[atomicAdd(u_active_count, 1u)] = i;
          return;
        }
      }
}
#endif
