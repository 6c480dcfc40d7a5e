import { describe, expect, it } from "vitest";
import { pb } from "../protocol";
import {
  brushCommandForKey,
  brushToProto,
  defaultBrushSettings,
  describeSelection,
  effectivePressure,
  kMaxStrokePoints,
  pressureRadiusFactor,
  previewCircles,
  selectionFromProto,
  StrokeRecorder,
  withRadii,
} from "./brush";

const key = (k: string, extra: Partial<{ ctrlKey: boolean; metaKey: boolean; shiftKey: boolean; altKey: boolean; targetIsEditable: boolean }> = {}) => ({
  key: k,
  ctrlKey: false,
  metaKey: false,
  shiftKey: false,
  altKey: false,
  targetIsEditable: false,
  ...extra,
});

describe("stroke recording", () => {
  it("normalizes points to the view, top-left origin, y down", () => {
    const r = new StrokeRecorder(200, 100);
    r.add(50, 25, 0.5);
    r.add(200, 100, 1);
    expect(r.strokePoints).toEqual([
      { x: 0.25, y: 0.25, pressure: 0.5 },
      { x: 1, y: 1, pressure: 1 },
    ]);
  });

  it("skips points closer than the minimum step and non-finite ones", () => {
    const r = new StrokeRecorder(100, 100, 2);
    expect(r.add(10, 10, 0.5)).toBe(true);
    expect(r.add(11, 10, 0.5)).toBe(false);
    expect(r.add(Number.NaN, 10, 0.5)).toBe(false);
    expect(r.add(13, 10, 0.5)).toBe(true);
    expect(r.length).toBe(2);
  });

  it("stays within the message bound and keeps the stroke's last point", () => {
    const r = new StrokeRecorder(10000, 10, 1);
    for (let i = 0; i < 5000; ++i) r.add(i * 2, 5, 0.5);
    expect(r.length).toBeLessThanOrEqual(kMaxStrokePoints + 1);
    expect(r.strokePoints.at(-1)!.x).toBeCloseTo(9998 / 10000);
    expect(r.strokePoints[0]!.x).toBe(0);
  });
});

describe("pressure and preview", () => {
  it("follows the server's rule: 0.5 nominal, 0.1x..2x", () => {
    expect(pressureRadiusFactor(0.5)).toBe(1);
    expect(pressureRadiusFactor(1)).toBe(2);
    expect(pressureRadiusFactor(0)).toBe(0.1);
    expect(effectivePressure("mouse", 0)).toBe(0.5);
    expect(effectivePressure("pen", 0.8)).toBe(0.8);
    expect(effectivePressure("pen", 0)).toBe(0.5);
  });

  it("previews one pair of circles per point, scaled by pressure", () => {
    const s = defaultBrushSettings();
    const circles = previewCircles([{ x: 0.5, y: 0.25, pressure: 1 }, { x: 0, y: 0, pressure: 0.25 }], { width: 400, height: 200 }, s);
    expect(circles).toEqual([
      { x: 200, y: 50, inner: 20, outer: 60 },
      { x: 0, y: 0, inner: 5, outer: 15 },
    ]);
    const flat = previewCircles([{ x: 0, y: 0, pressure: 1 }], { width: 1, height: 1 }, { ...s, pressureScalesSize: false });
    expect(flat[0]!.inner).toBe(10);
  });

  it("keeps r2 >= r1 within the server's range", () => {
    const s = withRadii(defaultBrushSettings(), 50, 20);
    expect(s.innerRadiusPx).toBe(50);
    expect(s.outerRadiusPx).toBe(50);
    expect(withRadii(s, 0, 0).innerRadiusPx).toBe(0.5);
  });
});

describe("Brush message", () => {
  it("carries the stroke, settings, camera, viewport and id and round-trips", () => {
    const r = new StrokeRecorder(320, 240);
    r.add(160, 120, 0.5);
    r.add(170, 120, 0.7);
    const s = { ...defaultBrushSettings(), tool: "erase" as const, threshold: 0.2 };
    const camera: pb.ICamera = { viewId: 0, distance: 100, projection: pb.Projection.PROJECTION_ORTHOGRAPHIC };
    const brush = brushToProto(r, s, 2, camera, 7);
    const decoded = pb.ClientMessage.decode(pb.ClientMessage.encode({ seq: 1, brush }).finish());
    expect(decoded.msg).toBe("brush");
    expect(decoded.brush!.type).toBe(pb.BrushType.BRUSH_TYPE_ERASE);
    expect(decoded.brush!.channelIndex).toBe(2);
    expect(decoded.brush!.points).toHaveLength(2);
    expect(decoded.brush!.points![0]!.x).toBeCloseTo(0.5);
    expect(decoded.brush!.settings!.seedThreshold).toBeCloseTo(0.2);
    expect(decoded.brush!.viewport!.width).toBe(320);
    expect(Number(decoded.brush!.strokeId)).toBe(7);
    expect(decoded.brush!.camera!.distance).toBe(100);
  });
});

describe("brush keys", () => {
  it("picks tools, leaves paint mode and maps undo/redo only while painting", () => {
    expect(brushCommandForKey(key("b"), false)).toEqual({ kind: "tool", tool: "select" });
    expect(brushCommandForKey(key("E"), true)).toEqual({ kind: "tool", tool: "erase" });
    expect(brushCommandForKey(key("Escape"), true)).toEqual({ kind: "leave" });
    expect(brushCommandForKey(key("Escape"), false)).toBeNull();
    expect(brushCommandForKey(key("z", { ctrlKey: true }), true)).toEqual({ kind: "undo" });
    expect(brushCommandForKey(key("z", { ctrlKey: true, shiftKey: true }), true)).toEqual({ kind: "redo" });
    expect(brushCommandForKey(key("z", { ctrlKey: true }), false)).toBeNull();
    expect(brushCommandForKey(key("b", { targetIsEditable: true }), false)).toBeNull();
    expect(brushCommandForKey(key("m"), true)).toBeNull();
  });
});

describe("selection state", () => {
  it("summarizes the server's statistics", () => {
    const s = selectionFromProto({ channelIndex: 1, selectedVoxels: 515, selectedVolumeUm3: 2979.5, meanIntensity: 0.5, undoSteps: 2 });
    expect(s.voxels).toBe(515);
    expect(describeSelection(s)).toBe("515 voxels · 3.0k µm³ · mean 0.500");
    expect(describeSelection(undefined)).toBe("nothing selected");
  });
});
