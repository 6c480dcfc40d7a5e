// Paint selection (SPEC §6) on the client, without the DOM: brush settings, stroke recording in
// normalized viewport coordinates with pen pressure, the local preview circles (drawn at once
// while the server computes), the Brush message and the brush keyboard shortcuts.
import { pb } from "../protocol";

export type BrushTool = "select" | "append" | "erase" | "diffuse";

export interface BrushSettings {
  tool: BrushTool;
  innerRadiusPx: number; // r1, drawing-buffer pixels
  outerRadiusPx: number; // r2 >= r1
  threshold: number; // seed threshold τ, 0..1
  valueFalloff: number; // k2², 0..1
  iterations: number; // N
  pressureScalesSize: boolean;
}

export function defaultBrushSettings(): BrushSettings {
  return { tool: "select", innerRadiusPx: 10, outerRadiusPx: 30, threshold: 0, valueFalloff: 0.008, iterations: 10, pressureScalesSize: true };
}

// r1 stays within 0.5..2048 and r2 >= r1, as the server requires.
export function withRadii(s: BrushSettings, inner: number, outer: number): BrushSettings {
  const r1 = Math.min(Math.max(inner, 0.5), 2048);
  const r2 = Math.min(Math.max(outer, r1), 2048);
  return { ...s, innerRadiusPx: r1, outerRadiusPx: r2 };
}

// The server's pressure rule (segment::pressure_radius_factor): a mouse's 0.5 is the nominal size,
// a pen spans 0.1x..2x.
export function pressureRadiusFactor(pressure: number): number {
  return Math.min(Math.max(2 * pressure, 0.1), 2);
}

export interface StrokePoint {
  x: number; // 0..1 of the view width, left to right
  y: number; // 0..1 of the view height, top to bottom
  pressure: number;
}

// The largest stroke one message carries: 12 bytes per point keeps it far below the server's
// 64 KiB input limit.
export const kMaxStrokePoints = 2000;

// PointerEvent.pressure: 0 for a hovering pen or a mouse without buttons; a mouse with a button
// down reports 0.5.
export function effectivePressure(pointerType: string, pressure: number): number {
  if (pointerType === "mouse" || !(pressure > 0)) return 0.5;
  return Math.min(pressure, 1);
}

// Collects one stroke. Points closer than `minStepPx` (drawing-buffer pixels) to the previous one
// are skipped; beyond kMaxStrokePoints every other point is dropped (the stroke stays whole).
export class StrokeRecorder {
  private points: StrokePoint[] = [];
  private lastPx: { x: number; y: number } | null = null;

  constructor(
    private readonly viewWidthPx: number,
    private readonly viewHeightPx: number,
    private readonly minStepPx = 1.5,
  ) {}

  // (xPx, yPx): position in drawing-buffer pixels from the top-left corner.
  add(xPx: number, yPx: number, pressure: number): boolean {
    if (!Number.isFinite(xPx) || !Number.isFinite(yPx)) return false;
    if (this.lastPx !== null && Math.hypot(xPx - this.lastPx.x, yPx - this.lastPx.y) < this.minStepPx) return false;
    this.lastPx = { x: xPx, y: yPx };
    this.points.push({
      x: Math.min(Math.max(xPx / this.viewWidthPx, 0), 1),
      y: Math.min(Math.max(yPx / this.viewHeightPx, 0), 1),
      pressure: Math.min(Math.max(pressure, 0), 1),
    });
    if (this.points.length > kMaxStrokePoints) {
      const last = this.points[this.points.length - 1]!;
      this.points = this.points.filter((_, i) => i % 2 === 0);
      if (this.points[this.points.length - 1] !== last) this.points.push(last);
    }
    return true;
  }

  get length(): number {
    return this.points.length;
  }

  get strokePoints(): readonly StrokePoint[] {
    return this.points;
  }

  get viewport(): { width: number; height: number } {
    return { width: this.viewWidthPx, height: this.viewHeightPx };
  }
}

export interface PreviewCircle {
  x: number; // drawing-buffer pixels
  y: number;
  inner: number;
  outer: number;
}

// The brush circles of a stroke as the server will stamp them (pressure applied when asked).
export function previewCircles(points: readonly StrokePoint[], view: { width: number; height: number }, s: BrushSettings): PreviewCircle[] {
  return points.map((p) => {
    const f = s.pressureScalesSize ? pressureRadiusFactor(p.pressure) : 1;
    return { x: p.x * view.width, y: p.y * view.height, inner: s.innerRadiusPx * f, outer: s.outerRadiusPx * f };
  });
}

const kBrushTypes: Record<BrushTool, pb.BrushType> = {
  select: pb.BrushType.BRUSH_TYPE_SELECT,
  append: pb.BrushType.BRUSH_TYPE_APPEND,
  erase: pb.BrushType.BRUSH_TYPE_ERASE,
  diffuse: pb.BrushType.BRUSH_TYPE_DIFFUSE,
};

export function brushToProto(
  recorder: StrokeRecorder,
  s: BrushSettings,
  channelIndex: number,
  camera: pb.ICamera,
  strokeId: number,
): pb.IBrush {
  return {
    viewId: 0,
    channelIndex,
    type: kBrushTypes[s.tool],
    settings: {
      innerRadiusPx: s.innerRadiusPx,
      outerRadiusPx: s.outerRadiusPx,
      seedThreshold: s.threshold,
      valueFalloff: s.valueFalloff,
      iterations: s.iterations,
      pressureScalesSize: s.pressureScalesSize,
    },
    points: recorder.strokePoints.map((p) => ({ x: p.x, y: p.y, pressure: p.pressure })),
    camera,
    viewport: { viewId: 0, width: recorder.viewport.width, height: recorder.viewport.height },
    strokeId,
  };
}

export type BrushCommand =
  | { kind: "tool"; tool: BrushTool }
  | { kind: "leave" }
  | { kind: "undo" }
  | { kind: "redo" };

export interface BrushKey {
  key: string;
  ctrlKey: boolean;
  metaKey: boolean;
  shiftKey: boolean;
  altKey: boolean;
  targetIsEditable: boolean;
}

// B select, A append, E erase, D diffuse, Escape leaves paint mode; Ctrl/Cmd+Z undo,
// Ctrl/Cmd+Shift+Z or Ctrl+Y redo. Only while painting do Escape and undo/redo belong to the brush.
export function brushCommandForKey(k: BrushKey, painting: boolean): BrushCommand | null {
  if (k.targetIsEditable || k.altKey) return null;
  const key = k.key.length === 1 ? k.key.toLowerCase() : k.key;
  if (k.ctrlKey || k.metaKey) {
    if (!painting) return null;
    if (key === "z") return { kind: k.shiftKey ? "redo" : "undo" };
    if (key === "y") return { kind: "redo" };
    return null;
  }
  const tools: Record<string, BrushTool> = { b: "select", a: "append", e: "erase", d: "diffuse" };
  const tool = tools[key];
  if (tool !== undefined) return { kind: "tool", tool };
  if (key === "Escape" && painting) return { kind: "leave" };
  return null;
}

export interface SelectionSummary {
  channelIndex: number;
  strokeId: number;
  voxels: number;
  volumeUm3: number;
  meanIntensity: number;
  undoSteps: number;
  redoSteps: number;
}

export function selectionFromProto(m: pb.ISelectionState): SelectionSummary {
  return {
    channelIndex: m.channelIndex ?? 0,
    strokeId: Number(m.strokeId ?? 0),
    voxels: Number(m.selectedVoxels ?? 0),
    volumeUm3: m.selectedVolumeUm3 ?? 0,
    meanIntensity: m.meanIntensity ?? 0,
    undoSteps: m.undoSteps ?? 0,
    redoSteps: m.redoSteps ?? 0,
  };
}

export function describeSelection(s: SelectionSummary | undefined): string {
  if (s === undefined || s.voxels === 0) return "nothing selected";
  const volume = s.volumeUm3 >= 1000 ? `${(s.volumeUm3 / 1000).toFixed(1)}k µm³` : `${s.volumeUm3.toFixed(1)} µm³`;
  return `${s.voxels} voxels · ${volume} · mean ${s.meanIntensity.toFixed(3)}`;
}
