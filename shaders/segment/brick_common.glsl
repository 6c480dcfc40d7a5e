// Shared by the segment compute passes: one 8³ work group per listed brick (bricks the stroke can
// reach, segment/brick_list.cpp), voxel coordinates of this invocation, volume bounds.
layout(local_size_x = 8, local_size_y = 8, local_size_z = 8) in;

layout(std430, binding = 0) readonly buffer BrickList {
  ivec4 u_bricks[];
};
uniform int u_brick_count;
uniform ivec3 u_dims;

// Voxel of this invocation, or false when the brick index or voxel lies outside the volume.
// Bricks are laid out over a 2D grid of work groups (x first) to stay under the dispatch limit.
bool brick_voxel(out ivec3 voxel) {
  int brick = int(gl_WorkGroupID.y * gl_NumWorkGroups.x + gl_WorkGroupID.x);
  voxel = ivec3(0);
  if (brick >= u_brick_count) return false;
  voxel = u_bricks[brick].xyz + ivec3(gl_LocalInvocationID);
  return all(lessThan(voxel, u_dims));
}

// Mask values live on the u8 grid k/255 (an R8 image); quantize explicitly so every driver and the
// CPU twin round the same way (to nearest, ties up).
float quantize_u8(float u) { return floor(clamp(u, 0.0, 1.0) * 255.0 + 0.5) / 255.0; }
float quantize_u16(float u) { return floor(clamp(u, 0.0, 1.0) * 65535.0 + 0.5) / 65535.0; }
