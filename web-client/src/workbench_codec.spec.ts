import { describe, expect, it } from "vitest";
import { decodeServerMessage, pb } from "./protocol";
import { ClientStore, kMaxListedJobs } from "./store";
import { jobStatus, jobTitle } from "./ui/jobs_panel";
import {
  cancelMessage,
  clampImageSize,
  formatProbe,
  histogramBars,
  histogramFromProto,
  indeterminate,
  jobFromProto,
  kHistogramBins,
  leavesListWhenDone,
  runningLoad,
  movieRequest,
  probeFromProto,
  stillRequest,
  thresholdWindow,
  Throttle,
  type JobInfo,
} from "./workbench_codec";

function job(jobId: number, done = false, fraction = 0.5): JobInfo {
  return { jobId, kind: "movie", fraction, message: "", done, cancellable: !done, failed: false, cancelled: false };
}

describe("histogram", () => {
  it("decodes 256 bins and refuses other lengths", () => {
    const counts = Array.from({ length: kHistogramBins }, (_, i) => i);
    const bytes = pb.ServerMessage.encode({ histogram: { channelIndex: 1, timepoint: 3, counts, dataMin: 2, dataMax: 4095, voxels: 99 } }).finish();
    const decoded = decodeServerMessage(bytes);
    expect(decoded.ok).toBe(true);
    if (!decoded.ok) return;
    const h = histogramFromProto(decoded.message.histogram!);
    expect(h).not.toBeNull();
    expect(h!.channelIndex).toBe(1);
    expect(h!.counts[255]).toBe(255);
    expect(h!.dataMax).toBe(4095);
    expect(histogramFromProto({ counts: [1, 2, 3] })).toBeNull();
  });

  it("scales bars linearly or logarithmically to the tallest bin", () => {
    expect(histogramBars([0, 10, 100], false)).toEqual([0, 0.1, 1]);
    const log = histogramBars([0, 10, 100], true);
    expect(log[2]).toBe(1);
    expect(log[1]).toBeCloseTo(Math.log1p(10) / Math.log1p(100));
    expect(log[1]).toBeGreaterThan(0.1); // small bins stay visible in log scale
    expect(histogramBars([0, 0], true)).toEqual([0, 0]);
  });

  it("places the threshold window with its soft edges, clamped", () => {
    expect(thresholdWindow(0.2, 0.6, 0.1)).toEqual({ from: 0.2, to: 0.6, softFrom: 0.1, softTo: 0.7 });
    const w = thresholdWindow(0.05, 0.98, 0.1);
    expect(w.softFrom).toBe(0);
    expect(w.softTo).toBe(1);
  });
});

describe("probe", () => {
  it("throttles to one message per interval and sends the last position of a burst", () => {
    let now = 0;
    const sent: number[] = [];
    const timers: { run: () => void; at: number }[] = [];
    const t = new Throttle<number>(50, (v) => sent.push(v), () => now, (run, ms) => {
      timers.push({ run, at: now + ms });
      return 0 as unknown as ReturnType<typeof setTimeout>;
    });
    t.push(1);
    now = 10;
    t.push(2);
    now = 20;
    t.push(3);
    expect(sent).toEqual([1]);
    expect(timers).toHaveLength(1);
    now = timers[0]!.at;
    timers[0]!.run();
    expect(sent).toEqual([1, 3]);
    now = 200;
    t.push(4);
    expect(sent).toEqual([1, 3, 4]);
  });

  it("formats position, voxel and each channel", () => {
    const r = probeFromProto({
      x: 0.5, y: 0.5, hit: true, positionUm: { x: 1.25, y: -2, z: 3 }, voxelX: 10, voxelY: 11, voxelZ: 4,
      values: [
        { channelIndex: 0, hit: true, value: 0.5, raw: 127.6, opacity: 0.5 },
        { channelIndex: 1, hit: false, value: 0.1, raw: 25, opacity: 0 },
      ],
    });
    const lines = formatProbe(r, ["GFP", ""], "u8");
    expect(lines[0]).toBe("x 1.3  y -2.0  z 3.0 µm");
    expect(lines[1]).toBe("voxel 10, 11, 4");
    expect(lines[2]).toBe("GFP: 128  (x 0.500)");
    expect(lines[3]).toBe("Channel 2: 25  (x 0.100, not visible)");
    expect(formatProbe({ ...r, hit: false }, [], "u8")).toEqual(["nothing visible under the cursor"]);
  });
});

describe("stills and movies", () => {
  it("clamps sizes to what the server accepts", () => {
    expect(clampImageSize(10000, 10)).toBe(4096);
    expect(clampImageSize(Number.NaN, 640)).toBe(640);
    expect(clampImageSize(0, 50)).toBe(50);
    expect(clampImageSize(123.4, 1)).toBe(123);
    expect(stillRequest(1920, 1080)).toMatchObject({ width: 1920, height: 1080, format: pb.ImageFormat.IMAGE_FORMAT_PNG });
  });

  it("builds ExportMovie within the protocol's ranges", () => {
    const m = movieRequest({ kind: "rotation", degrees: 180, axis: "y", frames: 99999, fps: 500, width: 320, height: 240 }, 5);
    expect(m.kind).toBe(pb.MovieKind.MOVIE_KIND_ROTATION);
    expect(m.axis).toBe(pb.MovieAxis.MOVIE_AXIS_Y);
    expect(m.frames).toBe(3600);
    expect(m.fps).toBe(120);
    expect(m.lastTimepoint).toBe(4);
    const t = movieRequest({ kind: "time", degrees: Number.NaN, axis: "view-up", frames: 0, fps: Number.NaN, width: 1, height: 1 }, 1);
    expect(t.kind).toBe(pb.MovieKind.MOVIE_KIND_TIME);
    expect(t.frames).toBe(1);
    expect(t.fps).toBe(25);
    expect(t.lastTimepoint).toBe(0);
  });

  it("addresses the whole layout or one view alone (stills and movies)", () => {
    expect(stillRequest(64, 48)).toMatchObject({ viewId: 0, singleView: false });
    expect(stillRequest(64, 48, "layout")).toMatchObject({ viewId: 0, singleView: false });
    expect(stillRequest(64, 48, 2)).toMatchObject({ viewId: 2, singleView: true });
    expect(stillRequest(64, 48, -1)).toMatchObject({ viewId: 0, singleView: false });
    const base = { kind: "rotation", degrees: 90, axis: "y", frames: 4, fps: 10, width: 64, height: 48 } as const;
    expect(movieRequest(base, 1)).toMatchObject({ viewId: 0, singleView: false });
    expect(movieRequest({ ...base, target: 1 }, 1)).toMatchObject({ viewId: 1, singleView: true });
    // The fields survive the wire.
    const bytes = pb.ClientMessage.encode({ seq: 3, requestStill: stillRequest(64, 48, 3) }).finish();
    const back = pb.ClientMessage.decode(bytes);
    expect(back.requestStill?.viewId).toBe(3);
    expect(back.requestStill?.singleView).toBe(true);
  });
});

describe("jobs", () => {
  it("decodes JobProgress and describes it", () => {
    const j = jobFromProto({ jobId: 3, kind: "segmentation", fraction: 1.7, message: "iteration 4", cancellable: true, state: pb.JobState.JOB_STATE_RUNNING });
    expect(j.fraction).toBe(1);
    expect(j.done).toBe(false);
    const ended = jobFromProto({ jobId: 3, state: pb.JobState.JOB_STATE_CANCELLED, cancellable: true });
    expect(ended.done && ended.cancelled && !ended.cancellable).toBe(true);
    expect(jobStatus(jobFromProto({ jobId: 4, kind: "brainbow", title: "Brainbow of channel 2", state: pb.JobState.JOB_STATE_QUEUED }))).toBe("queued");
    expect(jobTitle(jobFromProto({ jobId: 4, title: "Brainbow of channel 2" }))).toBe("Brainbow of channel 2");
    expect(jobTitle(j)).toBe("Segmentation");
    expect(jobStatus({ ...j, fraction: 0.25 })).toBe("25 % — iteration 4");
    expect(jobStatus({ ...j, done: true, cancelled: true })).toBe("cancelled");
    expect(jobStatus({ ...j, done: true, failed: true, message: "disk full" })).toBe("failed: disk full");
    expect(jobTitle({ ...j, kind: "export" })).toBe("Export");
  });

  it("keeps one entry per job in id order, bounded, dropping finished ones first", () => {
    const store = new ClientStore();
    store.updateJob(job(2));
    store.updateJob(job(1));
    store.updateJob({ ...job(2), fraction: 0.9 });
    expect(store.state.jobs.map((j) => j.jobId)).toEqual([1, 2]);
    expect(store.state.jobs[1]!.fraction).toBe(0.9);
    store.updateJob(job(3, true));
    for (let i = 4; i < 4 + kMaxListedJobs; ++i) store.updateJob(job(i));
    expect(store.state.jobs).toHaveLength(kMaxListedJobs);
    expect(store.state.jobs.find((j) => j.jobId === 3)).toBeUndefined();
    store.setJobDownload(4, { url: "/api/downloads/x", fileName: "m.zip" });
    store.updateJob(job(4, true, 1)); // the final JobProgress after MovieReady keeps the download
    expect(store.state.jobs.find((j) => j.jobId === 4)!.download?.fileName).toBe("m.zip");
    expect(jobStatus(store.state.jobs.find((j) => j.jobId === 4)!)).toBe("ready");
    store.dismissJob(4);
    expect(store.state.jobs.find((j) => j.jobId === 4)).toBeUndefined();
  });

  it("lets finished strokes leave the list and cancels selection jobs through CANCEL_STROKE", () => {
    const S = pb.JobState;
    const stroke = jobFromProto({ jobId: 2 ** 40 + 5, kind: "stroke", title: "Stroke", state: S.JOB_STATE_RUNNING, cancellable: true });
    expect(leavesListWhenDone(stroke)).toBe(false);
    expect(leavesListWhenDone(jobFromProto({ jobId: 7, kind: "stroke", state: S.JOB_STATE_DONE }))).toBe(true);
    expect(leavesListWhenDone(jobFromProto({ jobId: 7, kind: "selection", state: S.JOB_STATE_DONE }))).toBe(true);
    expect(leavesListWhenDone(jobFromProto({ jobId: 7, kind: "stroke", state: S.JOB_STATE_FAILED }))).toBe(false);
    expect(leavesListWhenDone(jobFromProto({ jobId: 7, kind: "movie", state: S.JOB_STATE_DONE }))).toBe(false);
    expect(cancelMessage(stroke, 2)).toEqual({
      selectionCommand: { channelIndex: 2, action: pb.SelectionCommand.Action.ACTION_CANCEL_STROKE },
    });
    const load = jobFromProto({ jobId: 2 ** 40 + 7, kind: "loading", title: "Opening cells.tif", message: "reading", state: S.JOB_STATE_RUNNING });
    expect(indeterminate(load)).toBe(true);
    expect(jobStatus(load)).toBe("reading");
    expect(leavesListWhenDone({ ...load, done: true })).toBe(true);
    expect(leavesListWhenDone({ ...load, done: true, failed: true })).toBe(false);
    expect(indeterminate(stroke)).toBe(false);
    const movie = jobFromProto({ jobId: 2 ** 40 + 6, kind: "movie", state: S.JOB_STATE_RUNNING, cancellable: true });
    expect(cancelMessage(movie, 2)).toEqual({ cancelJob: { jobId: 2 ** 40 + 6 } });
  });

  it("shows a dataset load as a determinate, cancellable bar once its read reports a fraction", () => {
    const S = pb.JobState;
    const id = 2 ** 40 + 9;
    const first = jobFromProto({ jobId: id, kind: "loading", title: "Opening big.tif", message: "reading", state: S.JOB_STATE_RUNNING, cancellable: true, fraction: 0 });
    expect(indeterminate(first)).toBe(true);
    expect(first.cancellable).toBe(true);
    expect(cancelMessage(first, 0)).toEqual({ cancelJob: { jobId: id } });
    const reading = jobFromProto({ jobId: id, kind: "loading", title: "Opening big.tif", message: "reading", state: S.JOB_STATE_RUNNING, cancellable: true, fraction: 0.375 });
    expect(indeterminate(reading)).toBe(false);
    expect(jobStatus(reading)).toBe("38 % — reading");
    const store = new ClientStore();
    store.updateJob(first);
    store.updateJob(reading);
    expect(store.state.jobs).toHaveLength(1);
    expect(store.state.jobs[0]!.fraction).toBe(0.375);
    // The cancelled end stays listed (the old dataset is still shown), without Cancel.
    const cancelled = jobFromProto({ jobId: id, kind: "loading", title: "Opening big.tif", message: "cancelled", state: S.JOB_STATE_CANCELLED, cancellable: true });
    expect(cancelled.cancellable).toBe(false);
    expect(indeterminate(cancelled)).toBe(false);
    expect(leavesListWhenDone(cancelled)).toBe(false);
    expect(jobStatus(cancelled)).toBe("cancelled");
    const done = jobFromProto({ jobId: id, kind: "loading", state: S.JOB_STATE_DONE, fraction: 1 });
    expect(leavesListWhenDone(done)).toBe(true);
    // Fractions outside 0..1 are clamped.
    expect(jobFromProto({ jobId: id, kind: "loading", state: S.JOB_STATE_RUNNING, fraction: 3 }).fraction).toBe(1);
  });

  it("finds the running load for the dataset browser's bar", () => {
    const S = pb.JobState;
    const movie = jobFromProto({ jobId: 3, kind: "movie", state: S.JOB_STATE_RUNNING, cancellable: true });
    const oldLoad = jobFromProto({ jobId: 4, kind: "loading", state: S.JOB_STATE_CANCELLED });
    const load = jobFromProto({ jobId: 5, kind: "loading", state: S.JOB_STATE_RUNNING, cancellable: true, fraction: 0.5 });
    expect(runningLoad([])).toBeUndefined();
    expect(runningLoad([movie, oldLoad])).toBeUndefined();
    expect(runningLoad([movie, oldLoad, load])?.jobId).toBe(5);
    const store = new ClientStore();
    store.updateJob(load);
    expect(runningLoad(store.state.jobs)?.fraction).toBe(0.5);
    store.updateJob(jobFromProto({ jobId: 5, kind: "loading", state: S.JOB_STATE_CANCELLED }));
    expect(runningLoad(store.state.jobs)).toBeUndefined();
  });

  it("stores histograms per channel and clears the probe when switched off", () => {
    const store = new ClientStore();
    store.setHistogram({ channelIndex: 2, timepoint: 0, counts: new Array(256).fill(1), dataMin: 0, dataMax: 1, voxels: 256 });
    expect(store.state.histograms).toHaveLength(3);
    expect(store.state.histograms[0]).toBeNull();
    store.setProbe(probeFromProto({ hit: true }));
    store.setProbeEnabled(false);
    expect(store.state.probe).toBeNull();
  });
});
