// State and pure logic of the Labels panel (issue #8): the session's label set as the server
// reports it, the component rows, the tracks summary and the running job; plus the messages the
// panel sends. No DOM here, so Vitest covers it in node.
import type { CameraState, Vec3 } from "../camera";
import { pb, u64 } from "../protocol";

export type LabelPresetName = "thesis" | "cells" | "tracking";
export type LabelRenderName = "dvr" | "mip-shaded";
export type SortKey = "voxels" | "id" | "volume" | "mean";

export interface ComponentRow {
  id: number;
  voxels: number;
  volumeUm3: number;
  centroidUm: Vec3;
  bboxMin: Vec3;
  bboxMax: Vec3;
  meanIntensity: number;
  minIntensity: number;
  maxIntensity: number;
  color: { r: number; g: number; b: number };
}

export interface LabelSetView {
  id: number;
  // brainbow / tracking: also a channel streamed from disk or over the GPU budget (the server
  // labels it, every timepoint of it, in tiles). threshold-components (a channel's foreground
  // components) and threshold-tracking (tracks of those) are no longer sent; kept for older servers.
  kind: "brainbow" | "tracking" | "threshold-tracking" | "selection-components" | "threshold-components";
  channel: number;
  firstTimepoint: number;
  lastTimepoint: number;
  displayedTimepoint: number;
  componentCount: number;
  showLabels: boolean;
  render: LabelRenderName;
  highlighted: number;
}

export interface TracksView {
  labelSetId: number;
  trackCount: number;
  pointCount: number;
  births: number;
  deaths: number;
  splits: number;
  merges: number;
  optimal: boolean;
}

export interface JobView {
  id: number;
  kind: string;
  fraction: number; // 0..1
  message: string;
  running: boolean;
}

export interface LabelModelState {
  labelSet: LabelSetView | null;
  rows: ComponentRow[]; // the rows received for the current label set, in server order
  totalComponents: number;
  tracks: TracksView | null;
  job: JobView | null;
}

export interface BrainbowForm {
  channel: number;
  timepoint: number;
  seed: number;
  threshold: number;
  preset: LabelPresetName;
}

export interface TrackingForm extends BrainbowForm {
  firstTimepoint: number;
  lastTimepoint: number;
}

const kPresets: Record<LabelPresetName, pb.LabelPreset> = {
  thesis: pb.LabelPreset.LABEL_PRESET_THESIS,
  cells: pb.LabelPreset.LABEL_PRESET_CELLS,
  tracking: pb.LabelPreset.LABEL_PRESET_TRACKING,
};

export const kComponentPage = 500;

function vec3(v: pb.IVec3 | null | undefined): Vec3 {
  return { x: v?.x ?? 0, y: v?.y ?? 0, z: v?.z ?? 0 };
}

export function renderName(r: pb.LabelRender | null | undefined): LabelRenderName {
  return r === pb.LabelRender.LABEL_RENDER_MIP_SHADED ? "mip-shaded" : "dvr";
}

export function renderToProto(r: LabelRenderName): pb.LabelRender {
  return r === "mip-shaded" ? pb.LabelRender.LABEL_RENDER_MIP_SHADED : pb.LabelRender.LABEL_RENDER_DVR;
}

export function labelSetFromProto(s: pb.ILabelState): LabelSetView | null {
  const id = u64(s.labelSetId);
  if (id === 0) return null;
  return {
    id,
    kind: s.kind === pb.LabelSetKind.LABEL_SET_KIND_TRACKING
      ? "tracking"
      : s.kind === pb.LabelSetKind.LABEL_SET_KIND_THRESHOLD_TRACKING
        ? "threshold-tracking"
        : s.kind === pb.LabelSetKind.LABEL_SET_KIND_SELECTION_COMPONENTS
          ? "selection-components"
          : s.kind === pb.LabelSetKind.LABEL_SET_KIND_THRESHOLD_COMPONENTS
            ? "threshold-components"
            : "brainbow",
    channel: s.channelIndex ?? 0,
    firstTimepoint: s.firstTimepoint ?? 0,
    lastTimepoint: s.lastTimepoint ?? 0,
    displayedTimepoint: s.displayedTimepoint ?? 0,
    componentCount: s.componentCount ?? 0,
    showLabels: s.showLabels ?? false,
    render: renderName(s.render),
    highlighted: s.highlightedComponent ?? 0,
  };
}

export function componentFromProto(c: pb.IComponentStats): ComponentRow {
  return {
    id: c.id ?? 0,
    voxels: u64(c.voxels),
    volumeUm3: c.volumeUm3 ?? 0,
    centroidUm: vec3(c.centroidUm),
    bboxMin: vec3(c.bboxMin),
    bboxMax: vec3(c.bboxMax),
    meanIntensity: c.meanIntensity ?? 0,
    minIntensity: c.minIntensity ?? 0,
    maxIntensity: c.maxIntensity ?? 0,
    color: { r: c.color?.r ?? 0, g: c.color?.g ?? 0, b: c.color?.b ?? 0 },
  };
}

export class LabelModel {
  private s: LabelModelState = { labelSet: null, rows: [], totalComponents: 0, tracks: null, job: null };

  get state(): Readonly<LabelModelState> {
    return this.s;
  }

  // Returns true when the panel must re-render.
  applyLabelState(message: pb.ILabelState): boolean {
    const next = labelSetFromProto(message);
    const previousId = this.s.labelSet?.id ?? 0;
    const nextId = next?.id ?? 0;
    const timepointChanged = next !== null && this.s.labelSet !== null && next.displayedTimepoint !== this.s.labelSet.displayedTimepoint;
    if (nextId !== previousId || timepointChanged) {
      // Rows belong to one label set and timepoint; the server pushes the new first page.
      this.s = { ...this.s, rows: [], totalComponents: next?.componentCount ?? 0 };
      if (nextId !== previousId) this.s.tracks = null;
    }
    this.s = { ...this.s, labelSet: next };
    return true;
  }

  applyComponentList(list: pb.IComponentList): boolean {
    const id = u64(list.labelSetId);
    if (this.s.labelSet === null || id !== this.s.labelSet.id) return false;
    const incoming = (list.components ?? []).map(componentFromProto);
    const offset = list.offset ?? 0;
    // Pages arrive in order; an offset-0 page replaces what we had, a later one appends.
    const rows = offset === 0 ? incoming : [...this.s.rows.slice(0, offset), ...incoming];
    this.s = { ...this.s, rows, totalComponents: list.totalComponents ?? rows.length };
    return true;
  }

  applyTracks(t: pb.ITracks): boolean {
    this.s = {
      ...this.s,
      tracks: {
        labelSetId: u64(t.labelSetId),
        trackCount: t.trackCount ?? 0,
        pointCount: t.pointCount ?? 0,
        births: t.births ?? 0,
        deaths: t.deaths ?? 0,
        splits: t.splits ?? 0,
        merges: t.merges ?? 0,
        optimal: t.optimal ?? true,
      },
    };
    return true;
  }

  applyJob(job: JobView): boolean {
    this.s = { ...this.s, job };
    return true;
  }

  // The next page to ask for, or null when every row is here.
  nextPageOffset(): number | null {
    if (this.s.labelSet === null) return null;
    return this.s.rows.length < this.s.totalComponents ? this.s.rows.length : null;
  }
}

export function sortRows(rows: readonly ComponentRow[], key: SortKey, descending: boolean): ComponentRow[] {
  const value = (r: ComponentRow): number => {
    switch (key) {
      case "voxels":
        return r.voxels;
      case "id":
        return r.id;
      case "volume":
        return r.volumeUm3;
      case "mean":
        return r.meanIntensity;
    }
  };
  const sign = descending ? -1 : 1;
  // Ties by id so the order is stable across re-renders.
  return [...rows].sort((a, b) => sign * (value(a) - value(b)) || a.id - b.id);
}

export type FormCheck<T> = { ok: true; message: T } | { ok: false; error: string };

function checkCommon(f: BrainbowForm): string | null {
  if (!Number.isInteger(f.seed) || f.seed < 0 || f.seed > 0xffffffff) return "seed must be a whole number ≥ 0";
  if (!Number.isFinite(f.threshold) || f.threshold < 0 || f.threshold > 1) return "threshold must be between 0 and 1";
  if (!Number.isInteger(f.channel) || f.channel < 0) return "choose a channel";
  return null;
}

function paramsToProto(f: BrainbowForm): pb.IBrainbowParams {
  return { seed: f.seed, foregroundThreshold: f.threshold, preset: kPresets[f.preset] };
}

export function runBrainbowMessage(f: BrainbowForm): FormCheck<pb.IRunBrainbow> {
  const error = checkCommon(f);
  if (error !== null) return { ok: false, error };
  if (!Number.isInteger(f.timepoint) || f.timepoint < 0) return { ok: false, error: "timepoint must be ≥ 0" };
  return { ok: true, message: { channelIndex: f.channel, timepoint: f.timepoint, params: paramsToProto(f) } };
}

export function runTrackingMessage(f: TrackingForm, timepointCount: number): FormCheck<pb.IRunTracking> {
  const error = checkCommon(f);
  if (error !== null) return { ok: false, error };
  if (timepointCount < 2) return { ok: false, error: "tracking needs a time series (this dataset has one time point)" };
  const { firstTimepoint: first, lastTimepoint: last } = f;
  if (!Number.isInteger(first) || !Number.isInteger(last) || first < 0 || last >= timepointCount || first >= last) {
    return { ok: false, error: `choose first < last within 0..${timepointCount - 1}` };
  }
  return { ok: true, message: { channelIndex: f.channel, firstTimepoint: first, lastTimepoint: last, params: paramsToProto(f) } };
}

// The camera looking at a component: same orientation and zoom, target at its centroid. Centroids
// are in dataset box coordinates (corner at 0); the world has the box centred at the origin.
export function cameraOnComponent(camera: CameraState, centroidUm: Vec3, extentUm: Vec3): CameraState {
  return {
    ...camera,
    target: { x: centroidUm.x - extentUm.x / 2, y: centroidUm.y - extentUm.y / 2, z: centroidUm.z - extentUm.z / 2 },
    orientation: { ...camera.orientation },
  };
}

export function csvKindName(kind: pb.LabelCsvKind | null | undefined): string {
  switch (kind) {
    case pb.LabelCsvKind.LABEL_CSV_KIND_COMPONENTS:
      return "components";
    case pb.LabelCsvKind.LABEL_CSV_KIND_TRACKS:
      return "tracks";
    case pb.LabelCsvKind.LABEL_CSV_KIND_TRACK_EVENTS:
      return "track-events";
    default:
      return "labels";
  }
}
