// The web workbench features of issue #7, wired in one place so app.ts stays a switchboard:
// histograms under the threshold sliders, the hover value probe, server-rendered PNG stills and
// movies as one-time downloads, and the job list with progress and cancel.
import type { Command } from "./keyboard";
import type { pb } from "./protocol";
import type { ClientStore, ClientState, StateKey } from "./store";
import { ExportPanel } from "./ui/export_panel";
import { HistogramView } from "./ui/histogram_view";
import { JobsPanel } from "./ui/jobs_panel";
import { ProbeOverlay } from "./ui/probe_overlay";
import {
  cancelMessage,
  histogramFromProto,
  jobFromProto,
  leavesListWhenDone,
  movieRequest,
  probeFromProto,
  stillRequest,
  Throttle,
  type ExportTarget,
  type MovieSettings,
} from "./workbench_codec";
import { probeTarget, shownLayout } from "./views";

const kProbeIntervalMs = 50; // at most 20 probes per second

export interface WorkbenchHost {
  store: ClientStore;
  canvas: HTMLCanvasElement;
  stage: HTMLElement;
  panel: HTMLElement;
  // Sends when connected and welcomed; returns the message's seq or null.
  send(message: Omit<pb.IClientMessage, "seq">): number | null;
  nowMs(): number;
}

export class WorkbenchFeatures {
  private readonly histogram: HistogramView;
  private readonly probeOverlay: ProbeOverlay;
  private readonly jobs: JobsPanel;
  private readonly exports: ExportPanel;
  private readonly probes: Throttle<{ viewId: number; x: number; y: number }>;
  private pendingStillSeq: number | null = null;

  constructor(private readonly host: WorkbenchHost) {
    const store = host.store;
    this.histogram = new HistogramView((log) => store.setHistogramLog(log));
    this.probeOverlay = new ProbeOverlay(host.canvas, () => shownLayout(store.state.scene, store.independent));
    this.jobs = new JobsPanel({
      cancel: (jobId) => this.cancelJob(jobId),
      dismiss: (jobId) => store.dismissJob(jobId),
    });
    this.exports = new ExportPanel(
      { saveStill: (w, h, target) => this.saveStill(w, h, target), exportMovie: (m) => this.exportMovie(m) },
      this.jobs,
    );
    this.probes = new Throttle(kProbeIntervalMs, (p) => host.send({ probe: p }));
    host.stage.append(this.probeOverlay.element);
    this.mountPanels();
    this.bindProbe();
  }

  // The histogram sits right under the threshold sliders it illustrates; the export section goes
  // after the panel's other sections.
  private mountPanels(): void {
    const soft = this.host.panel.querySelector('[data-control="channel-softThreshold"]')?.closest(".slider");
    const properties = this.host.panel.querySelector('[data-panel="channel-properties"]');
    if (soft) soft.after(this.histogram.element);
    else properties?.append(this.histogram.element);
    this.host.panel.append(this.exports.element);
  }

  private bindProbe(): void {
    const canvas = this.host.canvas;
    canvas.addEventListener("pointermove", (e) => {
      // Only hovering probes: a drag is a camera gesture and its frames change under the cursor.
      if (e.buttons !== 0 || e.pointerType === "touch" || !this.host.store.state.probeEnabled) return;
      const rect = canvas.getBoundingClientRect();
      if (rect.width <= 0 || rect.height <= 0) return;
      // In a 2- or 4-view layout the probe asks the view under the pointer, in its tile's coordinates.
      const store = this.host.store;
      const layout = shownLayout(store.state.scene, store.independent);
      this.probes.push(probeTarget(layout, rect.width, rect.height, e.clientX - rect.left, e.clientY - rect.top));
    });
    canvas.addEventListener("pointerleave", () => {
      this.probes.cancel();
      this.host.store.setProbe(null);
    });
    canvas.addEventListener("pointerdown", () => {
      this.probes.cancel();
      this.host.store.setProbe(null);
    });
  }

  render(state: Readonly<ClientState>, changed: ReadonlySet<StateKey>): void {
    this.histogram.render(state, changed);
    this.probeOverlay.render(state, changed);
    this.jobs.render(state, changed);
    this.exports.render(state, changed, shownLayout(state.scene, this.host.store.independent));
  }

  // Returns true when the message was one of ours.
  onMessage(message: pb.ServerMessage): boolean {
    const store = this.host.store;
    switch (message.msg) {
      case "histogram": {
        const h = message.histogram ? histogramFromProto(message.histogram) : null;
        if (h !== null) store.setHistogram(h);
        return true;
      }
      case "probeResult":
        if (message.probeResult && store.state.probeEnabled) store.setProbe(probeFromProto(message.probeResult));
        return true;
      case "still": {
        const s = message.still;
        if (s?.downloadUrl) {
          this.pendingStillSeq = null;
          download(s.downloadUrl, s.fileName || "fluocast.png");
          store.showInfo(`image saved: ${s.width ?? 0}×${s.height ?? 0} PNG`, this.host.nowMs());
        }
        return true;
      }
      case "movieReady": {
        const m = message.movieReady;
        if (m?.downloadUrl) {
          const fileName = m.fileName || `fluocast-movie.${m.format || "zip"}`;
          store.setJobDownload(Number(m.jobId ?? 0), { url: m.downloadUrl, fileName });
          download(m.downloadUrl, fileName);
          store.showInfo(`movie ready: ${m.frames ?? 0} frames (${m.format})`, this.host.nowMs());
        }
        return true;
      }
      case "jobProgress":
        if (message.jobProgress) {
          const job = jobFromProto(message.jobProgress);
          if (leavesListWhenDone(job)) store.dismissJob(job.jobId);
          else store.updateJob(job);
        }
        return true;
      default:
        return false;
    }
  }

  // Keyboard commands of these features; false for the others.
  run(command: Command): boolean {
    const store = this.host.store;
    switch (command) {
      case "save-image":
        this.exports.saveStill();
        return true;
      case "export-movie":
        this.exports.exportMovie();
        return true;
      case "toggle-probe":
        store.setProbeEnabled(!store.state.probeEnabled);
        store.showInfo(store.state.probeEnabled ? "value probe on" : "value probe off", this.host.nowMs());
        return true;
      case "histogram-log":
        store.setHistogramLog(!store.state.histogramLog);
        return true;
      case "cancel-job": {
        const running = [...store.state.jobs].reverse().find((j) => !j.done && j.cancellable);
        if (running !== undefined) this.cancelJob(running.jobId);
        return true;
      }
      default:
        return false;
    }
  }

  private cancelJob(jobId: number): void {
    const state = this.host.store.state;
    const job = state.jobs.find((j) => j.jobId === jobId);
    if (job !== undefined) this.host.send(cancelMessage(job, state.selectedChannel));
  }

  saveStill(width: number, height: number, target: ExportTarget = "layout"): void {
    if (this.pendingStillSeq !== null) {
      this.host.store.showInfo("an image is already being rendered", this.host.nowMs());
      return;
    }
    const request = stillRequest(width, height, target);
    this.pendingStillSeq = this.host.send({ requestStill: request });
    if (this.pendingStillSeq !== null) this.host.store.showInfo(`rendering ${request.width}×${request.height} PNG…`, this.host.nowMs());
  }

  // An Error for the still request ends the wait (the server refused or failed it).
  onError(requestSeq: number): void {
    if (requestSeq !== 0 && requestSeq === this.pendingStillSeq) this.pendingStillSeq = null;
  }

  exportMovie(settings: MovieSettings): void {
    const timepoints = this.host.store.state.dataset?.timepointCount ?? 1;
    this.host.send({ exportMovie: movieRequest(settings, timepoints) });
  }

  onDisconnect(): void {
    this.pendingStillSeq = null;
    this.probes.cancel();
  }
}

// A one-time server download: the browser fetches it itself (no copy in page memory).
function download(url: string, fileName: string): void {
  const link = document.createElement("a");
  link.href = url;
  link.download = fileName;
  link.rel = "noopener";
  document.body.append(link);
  link.click();
  link.remove();
}
