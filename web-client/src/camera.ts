// Orbit camera math, the browser twin of server/core/camera.cpp. World units are µm with the
// dataset's box centred at the origin; the camera looks down its own -z; `orientation` is the
// camera-to-world rotation. The client edits a local copy and sends the absolute state.

export interface Vec3 {
  x: number;
  y: number;
  z: number;
}

// Unit quaternion (w + xi + yj + zk).
export interface Quat {
  w: number;
  x: number;
  y: number;
  z: number;
}

export type Projection = "orthographic" | "perspective";

export interface CameraState {
  viewId: number;
  target: Vec3;
  orientation: Quat;
  distance: number; // eye to target (µm)
  fovYDeg: number; // perspective only
  orthoHeightUm: number; // visible world height, orthographic only
  projection: Projection;
}

export const kIdentityQuat: Quat = Object.freeze({ w: 1, x: 0, y: 0, z: 0 });

export function defaultCamera(): CameraState {
  return {
    viewId: 0,
    target: { x: 0, y: 0, z: 0 },
    orientation: { ...kIdentityQuat },
    distance: 100,
    fovYDeg: 30,
    orthoHeightUm: 100,
    projection: "orthographic",
  };
}

export function cloneCamera(c: CameraState): CameraState {
  return { ...c, target: { ...c.target }, orientation: { ...c.orientation } };
}

export function add(a: Vec3, b: Vec3): Vec3 {
  return { x: a.x + b.x, y: a.y + b.y, z: a.z + b.z };
}

export function scale(a: Vec3, s: number): Vec3 {
  return { x: a.x * s, y: a.y * s, z: a.z * s };
}

export function dot(a: Vec3, b: Vec3): number {
  return a.x * b.x + a.y * b.y + a.z * b.z;
}

export function cross(a: Vec3, b: Vec3): Vec3 {
  return { x: a.y * b.z - a.z * b.y, y: a.z * b.x - a.x * b.z, z: a.x * b.y - a.y * b.x };
}

export function length(a: Vec3): number {
  return Math.sqrt(dot(a, a));
}

export function normalize(a: Vec3): Vec3 {
  const n = length(a);
  return n > 0 ? scale(a, 1 / n) : { x: 0, y: 0, z: 0 };
}

// Hamilton product a*b: applying the result rotates by b first, then by a.
export function quatMultiply(a: Quat, b: Quat): Quat {
  return {
    w: a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z,
    x: a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
    y: a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x,
    z: a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w,
  };
}

export function quatNormalize(q: Quat): Quat {
  const n = Math.sqrt(q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z);
  if (!(n > 0) || !Number.isFinite(n)) return { ...kIdentityQuat };
  return { w: q.w / n, x: q.x / n, y: q.y / n, z: q.z / n };
}

// Rotation by `angle` radians about `axis` (right-handed).
export function quatFromAxisAngle(axis: Vec3, angle: number): Quat {
  const a = normalize(axis);
  const s = Math.sin(angle / 2);
  return { w: Math.cos(angle / 2), x: a.x * s, y: a.y * s, z: a.z * s };
}

export function rotate(q: Quat, v: Vec3): Vec3 {
  // v' = v + 2w(u x v) + 2 u x (u x v), u = (x, y, z)
  const u = { x: q.x, y: q.y, z: q.z };
  const t = scale(cross(u, v), 2);
  return add(add(v, scale(t, q.w)), cross(u, t));
}

export function cameraForward(c: CameraState): Vec3 {
  return normalize(rotate(c.orientation, { x: 0, y: 0, z: -1 }));
}

export function cameraUp(c: CameraState): Vec3 {
  return normalize(rotate(c.orientation, { x: 0, y: 1, z: 0 }));
}

export function cameraRight(c: CameraState): Vec3 {
  return normalize(rotate(c.orientation, { x: 1, y: 0, z: 0 }));
}

export function cameraEye(c: CameraState): Vec3 {
  return add(c.target, scale(cameraForward(c), -c.distance));
}

// Visible world height at the target distance (both projections).
export function viewHeightAtTarget(c: CameraState): number {
  if (c.projection === "perspective") {
    return 2 * c.distance * Math.tan(((c.fovYDeg * Math.PI) / 180) * 0.5);
  }
  return c.orthoHeightUm;
}

// Trackball orbit: yaw about the camera's up, pitch about its right (never flips at the poles).
// Positive yaw turns the view to the right, positive pitch turns it down (same as the server).
export function orbit(c: CameraState, yaw: number, pitch: number): CameraState {
  const yawQ = quatFromAxisAngle(cameraUp(c), -yaw);
  const pitchQ = quatFromAxisAngle(cameraRight(c), -pitch);
  const orientation = quatNormalize(quatMultiply(pitchQ, quatMultiply(yawQ, c.orientation)));
  return { ...cloneCamera(c), orientation };
}

// Pan by fractions of the view height: positive dx moves the content right, positive dy moves it
// down (screen convention), so the content follows the pointer.
export function pan(c: CameraState, dxFraction: number, dyFraction: number): CameraState {
  const h = viewHeightAtTarget(c);
  const offset = add(scale(cameraRight(c), -dxFraction * h), scale(cameraUp(c), dyFraction * h));
  return { ...cloneCamera(c), target: add(c.target, offset) };
}

// Zoom by a factor (>1 closer), clamped like the server's.
export function zoom(c: CameraState, factor: number): CameraState {
  const f = Math.min(Math.max(Number.isFinite(factor) ? factor : 1, 1e-3), 1e3);
  const out = cloneCamera(c);
  if (c.projection === "perspective") {
    out.distance = Math.max(c.distance / f, 1e-6);
  } else {
    out.orthoHeightUm = Math.max(c.orthoHeightUm / f, 1e-6);
  }
  return out;
}

// Pointer drag in CSS pixels -> orbit angles: one view height of drag turns the scene by π.
export function dragToOrbitAngles(dxPx: number, dyPx: number, viewHeightPx: number): { yaw: number; pitch: number } {
  const h = Math.max(viewHeightPx, 1);
  return { yaw: (dxPx / h) * Math.PI, pitch: (dyPx / h) * Math.PI };
}

// Wheel delta (pixels, deltaMode 0) -> zoom factor; scrolling down (positive) zooms out.
export function wheelToZoomFactor(deltaY: number): number {
  return Math.exp(-deltaY * 0.0015);
}

export type StandardView = "top" | "bottom" | "front" | "back" | "left" | "right";
export const kStandardViews: readonly StandardView[] = ["top", "bottom", "front", "back", "left", "right"];

// Rotation whose columns are the camera's right, up and back axes in world space.
export function quatFromBasis(right: Vec3, up: Vec3, back: Vec3): Quat {
  // Shepperd's method on the column matrix m[row][col].
  const m00 = right.x, m10 = right.y, m20 = right.z;
  const m01 = up.x, m11 = up.y, m21 = up.z;
  const m02 = back.x, m12 = back.y, m22 = back.z;
  const trace = m00 + m11 + m22;
  let q: Quat;
  if (trace > 0) {
    const s = Math.sqrt(trace + 1) * 2;
    q = { w: 0.25 * s, x: (m21 - m12) / s, y: (m02 - m20) / s, z: (m10 - m01) / s };
  } else if (m00 > m11 && m00 > m22) {
    const s = Math.sqrt(1 + m00 - m11 - m22) * 2;
    q = { w: (m21 - m12) / s, x: 0.25 * s, y: (m01 + m10) / s, z: (m02 + m20) / s };
  } else if (m11 > m22) {
    const s = Math.sqrt(1 + m11 - m00 - m22) * 2;
    q = { w: (m02 - m20) / s, x: (m01 + m10) / s, y: 0.25 * s, z: (m12 + m21) / s };
  } else {
    const s = Math.sqrt(1 + m22 - m00 - m11) * 2;
    q = { w: (m10 - m01) / s, x: (m02 + m20) / s, y: (m12 + m21) / s, z: 0.25 * s };
  }
  return quatNormalize(q);
}

// The browser twin of core::standard_camera: looks at the box of `extentUm` (centred at the origin)
// from a standard direction, framed with `margin` at the given aspect ratio. "top" looks down +z
// with image rows following +y and columns +x.
export function standardCamera(
  view: StandardView,
  extentUm: Vec3,
  aspect: number,
  projection: Projection,
  fovYDeg = 30,
  margin = 1.1,
): CameraState {
  const table: Record<StandardView, { forward: Vec3; up: Vec3; dims: [number, number, number] }> = {
    top: { forward: { x: 0, y: 0, z: 1 }, up: { x: 0, y: -1, z: 0 }, dims: [extentUm.x, extentUm.y, extentUm.z] },
    bottom: { forward: { x: 0, y: 0, z: -1 }, up: { x: 0, y: -1, z: 0 }, dims: [extentUm.x, extentUm.y, extentUm.z] },
    front: { forward: { x: 0, y: 1, z: 0 }, up: { x: 0, y: 0, z: -1 }, dims: [extentUm.x, extentUm.z, extentUm.y] },
    back: { forward: { x: 0, y: -1, z: 0 }, up: { x: 0, y: 0, z: -1 }, dims: [extentUm.x, extentUm.z, extentUm.y] },
    left: { forward: { x: 1, y: 0, z: 0 }, up: { x: 0, y: 0, z: -1 }, dims: [extentUm.y, extentUm.z, extentUm.x] },
    right: { forward: { x: -1, y: 0, z: 0 }, up: { x: 0, y: 0, z: -1 }, dims: [extentUm.y, extentUm.z, extentUm.x] },
  };
  const { forward, up, dims } = table[view];
  const [width, height, depth] = dims;
  const back = scale(forward, -1);
  const right = cross(up, back);
  const neededHeight = Math.max(height, width / Math.max(aspect, 1e-6)) * margin;
  const halfFov = ((fovYDeg * Math.PI) / 180) * 0.5;
  return {
    viewId: 0,
    target: { x: 0, y: 0, z: 0 },
    orientation: quatFromBasis(right, up, back),
    // Perspective: the front face of the box must fit, so add half the depth.
    distance: (neededHeight * 0.5) / Math.tan(halfFov) + depth * 0.5,
    fovYDeg,
    orthoHeightUm: neededHeight,
    projection,
  };
}
