// Plain types and conversions for the web workbench messages (issue #7): Histogram, ProbeResult,
// JobProgress, Still, MovieReady, and the outgoing RequestStill / ExportMovie / Probe.
import { pb, u64, type Rgb } from "./protocol";

export const kHistogramBins = 256;

export interface HistogramData {
  channelIndex: number;
  timepoint: number;
  counts: number[]; // 256 bins of x in [0, 1]
  dataMin: number;
  dataMax: number;
  voxels: number;
}

export interface ProbeChannelValue {
  channelIndex: number;
  hit: boolean;
  value: number; // transfer-function input x (0..1)
  raw: number; // stored value in data units
  opacity: number;
}

export interface ProbeReading {
  viewId?: number; // the view probed (multi-view layouts); x, y lie in its tile
  x: number;
  y: number;
  hit: boolean;
  positionUm: { x: number; y: number; z: number };
  voxel: { x: number; y: number; z: number };
  values: ProbeChannelValue[];
}

export interface JobInfo {
  jobId: number;
  kind: string;
  title?: string;
  queued?: boolean;
  fraction: number;
  message: string;
  done: boolean;
  cancellable: boolean;
  failed: boolean;
  cancelled: boolean;
  download?: { url: string; fileName: string };
}

export function histogramFromProto(p: pb.IHistogram): HistogramData | null {
  const counts = (p.counts ?? []).map((c) => u64(c));
  if (counts.length !== kHistogramBins) return null;
  return {
    channelIndex: p.channelIndex ?? 0,
    timepoint: p.timepoint ?? 0,
    counts,
    dataMin: p.dataMin ?? 0,
    dataMax: p.dataMax ?? 0,
    voxels: u64(p.voxels),
  };
}

export function probeFromProto(p: pb.IProbeResult): ProbeReading {
  const v3 = (v: pb.IVec3 | null | undefined) => ({ x: v?.x ?? 0, y: v?.y ?? 0, z: v?.z ?? 0 });
  return {
    viewId: p.viewId ?? 0,
    x: p.x ?? 0,
    y: p.y ?? 0,
    hit: p.hit ?? false,
    positionUm: v3(p.positionUm),
    voxel: { x: p.voxelX ?? 0, y: p.voxelY ?? 0, z: p.voxelZ ?? 0 },
    values: (p.values ?? []).map((v) => ({
      channelIndex: v.channelIndex ?? 0,
      hit: v.hit ?? false,
      value: v.value ?? 0,
      raw: v.raw ?? 0,
      opacity: v.opacity ?? 0,
    })),
  };
}

export function jobFromProto(p: pb.IJobProgress): JobInfo {
  const state = p.state ?? pb.JobState.JOB_STATE_UNSPECIFIED;
  const S = pb.JobState;
  const done = state === S.JOB_STATE_DONE || state === S.JOB_STATE_FAILED || state === S.JOB_STATE_CANCELLED;
  return {
    jobId: u64(p.jobId),
    kind: p.kind ?? "",
    title: p.title ?? "",
    fraction: Math.min(Math.max(p.fraction ?? 0, 0), 1),
    message: p.message ?? "",
    done,
    queued: state === S.JOB_STATE_QUEUED,
    cancellable: (p.cancellable ?? false) && !done,
    failed: state === S.JOB_STATE_FAILED,
    cancelled: state === S.JOB_STATE_CANCELLED,
  };
}

// Paint-selection jobs (issue #6) come and go with every stroke: the job list shows them while
// they run and when they fail, not once they are done; and they are cancelled through
// SelectionCommand{CANCEL_STROKE} (the selection module's own cancel), not CancelJob.
const kSelectionJobKinds = new Set(["stroke", "selection"]);

export function isSelectionJob(job: Pick<JobInfo, "kind">): boolean {
  return kSelectionJobKinds.has(job.kind);
}

// Dataset reads: their length is known once the reader has found the planes or chunks to read,
// so the bar is indeterminate until the first fraction arrives, then determinate.
const kLoadingKinds = new Set(["loading"]);

export function isLoadingJob(job: Pick<JobInfo, "kind">): boolean {
  return kLoadingKinds.has(job.kind);
}

export function indeterminate(job: JobInfo): boolean {
  return !job.done && !job.queued && isLoadingJob(job) && job.fraction <= 0;
}

// The dataset read in progress (the newest, should the list hold several), if any.
export function runningLoad(jobs: readonly JobInfo[]): JobInfo | undefined {
  return [...jobs].reverse().find((j) => isLoadingJob(j) && !j.done);
}

// Whether a finished job leaves the list by itself (strokes come with every stroke; a finished
// load shows as the new dataset). Failures stay, with their reason, and so does a cancelled load
// (it says that the old dataset is still the one shown).
export function leavesListWhenDone(job: JobInfo): boolean {
  if (!job.done || job.failed) return false;
  return isSelectionJob(job) || (isLoadingJob(job) && !job.cancelled);
}

// The message that cancels `job`.
export function cancelMessage(job: JobInfo, selectedChannel: number): Omit<pb.IClientMessage, "seq"> {
  if (isSelectionJob(job)) {
    return { selectionCommand: { channelIndex: selectedChannel, action: pb.SelectionCommand.Action.ACTION_CANCEL_STROKE } };
  }
  return { cancelJob: { jobId: job.jobId } };
}

export type MovieKind = "rotation" | "time";
export type MovieAxis = "view-up" | "x" | "y" | "z";

// What a still or movie shows: the whole layout as seen (every view tiled) or one view alone.
export type ExportTarget = "layout" | number;

export interface MovieSettings {
  target?: ExportTarget; // absent = the layout
  kind: MovieKind;
  degrees: number;
  axis: MovieAxis;
  frames: number;
  fps: number;
  width: number;
  height: number;
}

export const kMaxStillSide = 4096;
export const kMaxMovieFrames = 3600;

// Sizes the server accepts (1..kMaxStillSide, integers); NaN falls back.
export function clampImageSize(value: number, fallback: number): number {
  if (!Number.isFinite(value) || value < 1) return Math.max(1, Math.min(kMaxStillSide, Math.round(fallback)));
  return Math.min(kMaxStillSide, Math.round(value));
}

function targetFields(target: ExportTarget | undefined): { viewId: number; singleView: boolean } {
  if (target === undefined || target === "layout" || !Number.isInteger(target) || target < 0) return { viewId: 0, singleView: false };
  return { viewId: target, singleView: true };
}

export function stillRequest(width: number, height: number, target: ExportTarget = "layout"): pb.IRequestStill {
  return {
    ...targetFields(target),
    width: clampImageSize(width, 1024),
    height: clampImageSize(height, 768),
    format: pb.ImageFormat.IMAGE_FORMAT_PNG,
  };
}

export function movieRequest(m: MovieSettings, timepointCount: number): pb.IExportMovie {
  const axes: Record<MovieAxis, pb.MovieAxis> = {
    "view-up": pb.MovieAxis.MOVIE_AXIS_VIEW_UP,
    x: pb.MovieAxis.MOVIE_AXIS_X,
    y: pb.MovieAxis.MOVIE_AXIS_Y,
    z: pb.MovieAxis.MOVIE_AXIS_Z,
  };
  const frames = Math.min(kMaxMovieFrames, Math.max(1, Math.round(Number.isFinite(m.frames) ? m.frames : 36)));
  return {
    kind: m.kind === "time" ? pb.MovieKind.MOVIE_KIND_TIME : pb.MovieKind.MOVIE_KIND_ROTATION,
    degrees: Number.isFinite(m.degrees) ? m.degrees : 360,
    axis: axes[m.axis],
    frames,
    fps: Math.min(120, Math.max(1, Number.isFinite(m.fps) ? m.fps : 25)),
    width: clampImageSize(m.width, 640),
    height: clampImageSize(m.height, 480),
    firstTimepoint: 0,
    lastTimepoint: Math.max(0, timepointCount - 1),
    format: pb.MovieFormat.MOVIE_FORMAT_UNSPECIFIED,
    ...targetFields(m.target),
  };
}

// Drops probe messages to at most one per interval; the last position of a burst is sent when
// the interval ends (so the overlay ends on where the cursor stopped).
export class Throttle<T> {
  private last = -Infinity;
  private pending: T | null = null;
  private timer: ReturnType<typeof setTimeout> | null = null;

  constructor(
    private readonly intervalMs: number,
    private readonly send: (value: T) => void,
    private readonly now: () => number = () => performance.now(),
    private readonly schedule: (run: () => void, ms: number) => ReturnType<typeof setTimeout> = (run, ms) => setTimeout(run, ms),
  ) {}

  push(value: T): void {
    const t = this.now();
    if (t - this.last >= this.intervalMs && this.timer === null) {
      this.last = t;
      this.send(value);
      return;
    }
    this.pending = value;
    if (this.timer === null) {
      this.timer = this.schedule(() => {
        this.timer = null;
        if (this.pending !== null) {
          const v = this.pending;
          this.pending = null;
          this.last = this.now();
          this.send(v);
        }
      }, Math.max(0, this.intervalMs - (t - this.last)));
    }
  }

  cancel(): void {
    if (this.timer !== null) clearTimeout(this.timer);
    this.timer = null;
    this.pending = null;
  }
}

// The overlay text of a probe reading: position, voxel and one line per channel.
export function formatProbe(r: ProbeReading, channelNames: string[], dtype: string): string[] {
  if (!r.hit) return ["nothing visible under the cursor"];
  const p = r.positionUm;
  const lines = [
    `x ${p.x.toFixed(1)}  y ${p.y.toFixed(1)}  z ${p.z.toFixed(1)} µm`,
    `voxel ${r.voxel.x}, ${r.voxel.y}, ${r.voxel.z}`,
  ];
  for (const v of r.values) {
    const name = channelNames[v.channelIndex] || `Channel ${v.channelIndex + 1}`;
    const raw = dtype === "f32" ? v.raw.toPrecision(4) : String(Math.round(v.raw));
    lines.push(`${name}: ${raw}  (x ${v.value.toFixed(3)}${v.hit ? "" : ", not visible"})`);
  }
  return lines;
}

// Histogram bar heights in [0, 1] (log: log(1 + n) scale, else linear), by the tallest bin.
export function histogramBars(counts: readonly number[], log: boolean): number[] {
  const f = log ? (n: number) => Math.log1p(n) : (n: number) => n;
  let max = 0;
  for (const c of counts) max = Math.max(max, f(c));
  return counts.map((c) => (max > 0 ? f(c) / max : 0));
}

// The threshold window in histogram coordinates [0, 1]: the full-opacity part [low, high] and the
// soft edges around it, clamped.
export function thresholdWindow(low: number, high: number, soft: number): { from: number; to: number; softFrom: number; softTo: number } {
  const c = (v: number) => Math.min(Math.max(v, 0), 1);
  return { from: c(low), to: c(high), softFrom: c(low - soft), softTo: c(high + soft) };
}

export function cssColor(c: Rgb, alpha = 1): string {
  const b = (v: number) => Math.round(Math.min(Math.max(v, 0), 1) * 255);
  return `rgb(${b(c.r)} ${b(c.g)} ${b(c.b)} / ${alpha})`;
}
