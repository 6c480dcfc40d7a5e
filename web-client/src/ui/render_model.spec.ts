import { describe, expect, it } from "vitest";
import { orbit, defaultCamera } from "../camera";
import { groupsFromProto, groupsToProto, kSyncAll, pb, viewFromProto, viewToProto, channelFromProto, channelToProto, type ChannelGroup } from "../protocol";
import {
  addGroup,
  alignClipToView,
  editGroup,
  eulerToQuat,
  fullClip,
  groupOf,
  kMaxGroups,
  moveChannel,
  oneSliceClip,
  quatToEuler,
  removeGroup,
  sliceOf,
  toggleSync,
} from "./render_model";

describe("clip plane controls (SPEC §5)", () => {
  it("angles round-trip through the plane set's quaternion", () => {
    for (const e of [{ x: 30, y: -20, z: 75 }, { x: -170, y: 60, z: 10 }, { x: 0, y: 0, z: 0 }]) {
      const q = eulerToQuat(e);
      expect(Math.hypot(q.w, q.x, q.y, q.z)).toBeCloseTo(1, 12);
      const back = quatToEuler(q);
      expect(back.x).toBeCloseTo(e.x, 9);
      expect(back.y).toBeCloseTo(e.y, 9);
      expect(back.z).toBeCloseTo(e.z, 9);
    }
    // 90° about z alone is the quaternion (cos 45°, 0, 0, sin 45°).
    const z90 = eulerToQuat({ x: 0, y: 0, z: 90 });
    expect(z90.w).toBeCloseTo(Math.SQRT1_2, 12);
    expect(z90.z).toBeCloseTo(Math.SQRT1_2, 12);
  });

  it("align-to-view takes the camera orientation and keeps the slabs", () => {
    const camera = orbit(defaultCamera(), 0.7, -0.3);
    const clip = { ...fullClip(), low: { x: 0.2, y: 0, z: 0.1 } };
    const aligned = alignClipToView(clip, camera.orientation);
    expect(aligned.rotation.w).toBeCloseTo(camera.orientation.w, 12);
    expect(aligned.rotation.x).toBeCloseTo(camera.orientation.x, 12);
    expect(aligned.low).toEqual({ x: 0.2, y: 0, z: 0.1 });
    expect(clip.rotation).toEqual({ w: 1, x: 0, y: 0, z: 0 }); // input untouched
    expect(alignClipToView(clip, { w: 0, x: 0, y: 0, z: 0 }).rotation).toEqual({ w: 1, x: 0, y: 0, z: 0 });
  });

  it("one slice is one voxel thick around the index, clamped, and is recognised", () => {
    const dims = { x: 64, y: 64, z: 16 };
    const rotated = { ...fullClip(), rotation: eulerToQuat({ x: 10, y: 0, z: 0 }) };
    const slice = oneSliceClip(rotated, "z", 5, dims.z);
    expect(slice.low.z).toBeCloseTo(5 / 16, 12);
    expect(slice.high.z).toBeCloseTo(6 / 16, 12);
    expect(slice.low.x).toBe(0);
    expect(slice.high.y).toBe(1);
    expect(slice.rotation).toEqual(rotated.rotation);
    expect(sliceOf(slice, dims)).toEqual({ axis: "z", index: 5 });
    expect(sliceOf(oneSliceClip(fullClip(), "x", 99, dims.x), dims)).toEqual({ axis: "x", index: 63 });
    expect(sliceOf(oneSliceClip(fullClip(), "y", -3, dims.y), dims)).toEqual({ axis: "y", index: 0 });
    expect(sliceOf(fullClip(), dims)).toBeNull();
    expect(sliceOf({ ...slice, low: { ...slice.low, x: 0.5 } }, dims)).toBeNull();
  });
});

describe("channel groups (SPEC §3)", () => {
  const base: ChannelGroup[] = [{ name: "Group 1", channels: [0, 1], mix: "composite", tone: { gamma: 1, luminance: 1, equalization: 0 }, sync: 8 }];

  it("a channel is in at most one group whatever the edit", () => {
    const added = addGroup(base, 1)!;
    expect(added).toHaveLength(2);
    expect(added[0]!.channels).toEqual([0]);
    expect(added[1]).toMatchObject({ name: "Group 2", channels: [1], mix: "depth" });
    const moved = moveChannel(added, 0, 1);
    expect(moved[0]!.channels).toEqual([]);
    expect(moved[1]!.channels).toEqual([1, 0]);
    expect(groupOf(moved, 0)).toBe(1);
    expect(groupOf(moveChannel(moved, 0, -1), 0)).toBe(-1);
    expect(removeGroup(moved, 0).map((g) => g.name)).toEqual(["Group 2"]);
    expect(base[0]!.channels).toEqual([0, 1]); // inputs untouched
  });

  it("stops at the group limit and edits name, mix and sync bits", () => {
    let groups: ChannelGroup[] = [];
    for (let i = 0; i < kMaxGroups; ++i) groups = addGroup(groups, i)!;
    expect(addGroup(groups, 9)).toBeNull();
    const edited = editGroup(base, 0, { name: "nuclei", mix: "layered", sync: toggleSync(base[0]!.sync, 1, true) });
    expect(edited[0]).toMatchObject({ name: "nuclei", mix: "layered", sync: 9 });
    expect(toggleSync(kSyncAll, 8, false)).toBe(kSyncAll - 8);
  });

  it("groups, channel tone, view equalization and overlays travel through the protocol", () => {
    const wire = groupsToProto(base);
    expect(wire[0]).toMatchObject({ name: "Group 1", channels: [0, 1], mix: pb.ChannelMix.CHANNEL_MIX_COMPOSITE, sync: 8 });
    const decoded = pb.SetGroups.decode(pb.SetGroups.encode({ groups: wire }).finish());
    expect(groupsFromProto(decoded.groups)).toEqual(base);
    const channel = channelFromProto({ tone: { gamma: 2, luminance: 0.5, equalization: 0.3 } });
    expect(channel.tone).toEqual({ gamma: 2, luminance: 0.5, equalization: 0.3 });
    expect(channelToProto(channel).tone).toEqual({ gamma: 2, luminance: 0.5, equalization: 0.3 });
    const view = viewFromProto({ tone: { gamma: 1.5, luminance: 1, equalization: 0.4 }, overlays: { shading: 0.2, shadow: 0.6, shadowDirectionDeg: 45 } });
    expect(view.toneEqualization).toBeCloseTo(0.4, 6);
    const out = viewToProto(view, defaultCamera());
    // A view edit sends the equalization back (a tone without it would switch equalization off).
    expect(out.tone?.equalization).toBeCloseTo(0.4, 6);
    expect(out.overlays).toMatchObject({ shadow: 0.6, shadowDirectionDeg: 45 });
  });
});
