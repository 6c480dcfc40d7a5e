// Camera rays and the dataset box, shared by the volume passes (mirrored in tests/reference/).
uniform vec2 u_viewport;      // pixels
uniform int u_perspective;    // 0 orthographic, 1 perspective
uniform vec3 u_eye;           // µm
uniform vec3 u_right;
uniform vec3 u_up;
uniform vec3 u_forward;
uniform vec2 u_half_view;     // ortho: half width/height in µm; perspective: tan(fov/2)*aspect, tan(fov/2)
uniform vec3 u_box_lo;        // dataset box in µm (centred at the origin)
uniform vec3 u_box_hi;
uniform vec3 u_extent;        // full dataset box size in µm
uniform mat3 u_clip_from_world;  // inverse rotation of the clipping plane set (SPEC §5)
uniform vec3 u_clip_lo;       // clipping planes in the plane set's frame, µm
uniform vec3 u_clip_hi;

void make_ray(vec2 pixel, out vec3 origin, out vec3 dir) {
  vec2 ndc = pixel / u_viewport * 2.0 - 1.0;
  if (u_perspective != 0) {
    origin = u_eye;
    dir = normalize(u_forward + u_right * (ndc.x * u_half_view.x) + u_up * (ndc.y * u_half_view.y));
  } else {
    origin = u_eye + u_right * (ndc.x * u_half_view.x) + u_up * (ndc.y * u_half_view.y);
    dir = u_forward;
  }
}

// Slab test of one box; t_near/t_far narrow the interval already found.
void slab(vec3 origin, vec3 dir, vec3 lo, vec3 hi, inout float t_near, inout float t_far) {
  vec3 inv = 1.0 / dir;  // ±Inf for axis-parallel rays is what the slab test wants
  vec3 t0 = (lo - origin) * inv;
  vec3 t1 = (hi - origin) * inv;
  vec3 tmin = min(t0, t1);
  vec3 tmax = max(t0, t1);
  t_near = max(t_near, max(max(tmin.x, tmin.y), tmin.z));
  t_far = min(t_far, min(min(tmax.x, tmax.y), tmax.z));
}

// The ray's interval inside the dataset box and inside the (rotated) clipping box.
// Orthographic rays extend behind the eye plane, perspective rays start at the eye.
bool intersect_box(vec3 origin, vec3 dir, out float t_near, out float t_far) {
  t_near = -3.0e38;
  t_far = 3.0e38;
  slab(origin, dir, u_box_lo, u_box_hi, t_near, t_far);
  slab(u_clip_from_world * origin, u_clip_from_world * dir, u_clip_lo, u_clip_hi, t_near, t_far);
  if (u_perspective != 0) t_near = max(t_near, 0.0);
  return t_far > t_near;
}

vec3 to_texture(vec3 p) { return p / u_extent + 0.5; }
