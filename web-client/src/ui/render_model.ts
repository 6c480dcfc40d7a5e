// Pure logic behind the issue #4 controls of the render panel: the clip plane set's rotation as
// angles, align-to-view, one-slice mode (SPEC §5) and edits of the channel-group list (SPEC §3).
import type { Quat } from "../camera";
import type { ChannelGroup, ClipBox } from "../protocol";

export type Axis = "x" | "y" | "z";
export const kAxes: readonly Axis[] = ["x", "y", "z"];

export interface EulerDeg {
  x: number;
  y: number;
  z: number;
}

function normalize(q: Quat): Quat {
  const n = Math.hypot(q.w, q.x, q.y, q.z);
  if (!(n > 0) || !Number.isFinite(n)) return { w: 1, x: 0, y: 0, z: 0 };
  return { w: q.w / n, x: q.x / n, y: q.y / n, z: q.z / n };
}

function multiply(a: Quat, b: Quat): Quat {
  return {
    w: a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z,
    x: a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
    y: a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x,
    z: a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w,
  };
}

function axisAngle(axis: Axis, deg: number): Quat {
  const h = (deg * Math.PI) / 360;
  const s = Math.sin(h);
  return { w: Math.cos(h), x: axis === "x" ? s : 0, y: axis === "y" ? s : 0, z: axis === "z" ? s : 0 };
}

// Rotation about z, then y, then x of the box axes (q = Rz * Ry * Rx): the sliders' angles.
export function eulerToQuat(e: EulerDeg): Quat {
  return normalize(multiply(multiply(axisAngle("z", e.z), axisAngle("y", e.y)), axisAngle("x", e.x)));
}

// The inverse of eulerToQuat, angles in (-180, 180] (y in [-90, 90]).
export function quatToEuler(q: Quat): EulerDeg {
  const { w, x, y, z } = normalize(q);
  const deg = (r: number) => (r * 180) / Math.PI;
  const sinY = Math.max(-1, Math.min(1, 2 * (w * y - z * x)));
  return {
    x: deg(Math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))),
    y: deg(Math.asin(sinY)),
    z: deg(Math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))),
  };
}

export function cloneClip(c: ClipBox): ClipBox {
  return { low: { ...c.low }, high: { ...c.high }, rotation: { ...c.rotation } };
}

export function fullClip(): ClipBox {
  return { low: { x: 0, y: 0, z: 0 }, high: { x: 1, y: 1, z: 1 }, rotation: { w: 1, x: 0, y: 0, z: 0 } };
}

// "Align to view" (as core's align_clip_to_view): the plane set takes the camera orientation, so
// its z planes face the viewer; the slabs stay.
export function alignClipToView(clip: ClipBox, cameraOrientation: Quat): ClipBox {
  return { ...cloneClip(clip), rotation: normalize(cameraOrientation) };
}

// One-slice mode (as core's one_slice_clip): the two planes of `axis` one voxel apart around
// voxel `index` (clamped), the other axes unclipped; the rotation is kept, so an aligned plane
// set gives a slice facing the viewer.
export function oneSliceClip(clip: ClipBox, axis: Axis, index: number, voxels: number): ClipBox {
  const n = Math.max(1, Math.round(voxels));
  const i = Math.min(Math.max(Math.round(index), 0), n - 1);
  const out = fullClip();
  out.rotation = { ...clip.rotation };
  out.low[axis] = i / n;
  out.high[axis] = (i + 1) / n;
  return out;
}

// The slice a clip box shows when it is in one-slice form (one axis one voxel thick, the others
// whole), else null.
export function sliceOf(clip: ClipBox, dims: { x: number; y: number; z: number }): { axis: Axis; index: number } | null {
  const eps = 1e-4;
  let found: { axis: Axis; index: number } | null = null;
  for (const axis of kAxes) {
    const whole = Math.abs(clip.low[axis]) < eps && Math.abs(clip.high[axis] - 1) < eps;
    if (whole) continue;
    const n = Math.max(1, dims[axis]);
    if (found !== null || Math.abs(clip.high[axis] - clip.low[axis] - 1 / n) > eps) return null;
    found = { axis, index: Math.round(clip.low[axis] * n) };
  }
  return found;
}

// ---- channel groups (SetGroups replaces the whole list) ----

export const kMaxGroups = 8;

// A new group holding `channel` (taken out of any other group); null at the group limit.
export function addGroup(groups: readonly ChannelGroup[], channel: number): ChannelGroup[] | null {
  if (groups.length >= kMaxGroups) return null;
  const rest = moveChannel(groups, channel, -1);
  let n = groups.length + 1;
  while (rest.some((g) => g.name === `Group ${n}`)) ++n;
  return [...rest, { name: `Group ${n}`, channels: [channel], mix: "depth", tone: { gamma: 1, luminance: 1, equalization: 0 }, sync: 0 }];
}

// Puts `channel` into group `target` (-1 = no group); it leaves the group it was in.
export function moveChannel(groups: readonly ChannelGroup[], channel: number, target: number): ChannelGroup[] {
  return groups.map((g, i) => {
    const channels = g.channels.filter((c) => c !== channel);
    if (i === target) channels.push(channel);
    return { ...g, channels, tone: { ...g.tone } };
  });
}

export function removeGroup(groups: readonly ChannelGroup[], index: number): ChannelGroup[] {
  return groups.filter((_, i) => i !== index).map((g) => ({ ...g, channels: [...g.channels], tone: { ...g.tone } }));
}

export function editGroup(groups: readonly ChannelGroup[], index: number, change: Partial<ChannelGroup>): ChannelGroup[] {
  return groups.map((g, i) =>
    i === index
      ? { ...g, ...change, channels: [...(change.channels ?? g.channels)], tone: { ...(change.tone ?? g.tone) } }
      : { ...g, channels: [...g.channels], tone: { ...g.tone } },
  );
}

export function toggleSync(sync: number, bit: number, on: boolean): number {
  return on ? sync | bit : sync & ~bit;
}

// Which group a channel is in (-1 = none).
export function groupOf(groups: readonly ChannelGroup[], channel: number): number {
  return groups.findIndex((g) => g.channels.includes(channel));
}
