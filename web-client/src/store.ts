// The one client-side store: it mirrors the server's scene (channels, view, camera) plus the
// connection and quality state. The UI renders from it and changes it only through these
// methods, so there is no second source of truth. Local edits apply optimistically; a SceneState
// from the server replaces the scene, except for parameters the user edited moments ago (their
// newer value is still on its way to the server).
import { cloneCamera, defaultCamera, type CameraState } from "./camera";
import { self, type PresenceState, type QualitySettings, type RoleName } from "./presence";
import type { ChannelGroup, ChannelParams, DatasetEntry, DatasetInfo, Playback, SceneSnapshot, ViewParams } from "./protocol";
import { sceneLayout, viewCount, viewOf, withView } from "./views";
import type { HistogramData, JobInfo, ProbeReading } from "./workbench_codec";

export type ConnectionStatus = "connecting" | "open" | "closed";

export interface QualityState {
  fps: number;
  latencyMs: number | null;
  kilobytesPerFrame: number;
  kilobitsPerSecond: number;
  tier: string;
  width: number;
  height: number;
  renderMs: number;
  encodeMs: number;
  roundTripMs: number | null; // WebSocket ping round trip
  resolutionLevel?: number; // pyramid level of the newest frame (0 = full resolution; issue #9)
}

export interface ErrorNotice {
  level: "error" | "info";
  code: string;
  message: string;
  atMs: number;
}

export interface ClientState {
  connection: ConnectionStatus;
  sessionId: string;
  token: string;
  role: string;
  serverVersion: string;
  renderer: string;
  dataset: DatasetInfo | null;
  scene: SceneSnapshot | null;
  camera: CameraState; // the local camera of the active view, authoritative while the user interacts
  // SPEC §3 views: the view the pointer last pressed in; view edits and camera input go to it.
  activeView: number;
  selectedChannel: number;
  quality: QualityState;
  error: ErrorNotice | null;
  // Datasets and time (issue #3): the server's listing (null until asked) and the timepoint of
  // the newest frame shown (the scene's timepoint is what the server has loaded last).
  datasets: DatasetEntry[] | null;
  datasetsTruncated: boolean;
  shownTimepoint: number;
  // Issue #5: this connection's id, who is connected, and the settings of the view we look at.
  clientId: number;
  presence: PresenceState | null;
  viewQuality: QualitySettings | null;
  // Web workbench (issue #7): server-computed histograms per channel (of the shown timepoint),
  // the newest probe reading, and the long jobs this client started.
  histograms: (HistogramData | null)[];
  histogramLog: boolean;
  probe: ProbeReading | null;
  probeEnabled: boolean;
  jobs: JobInfo[];
}

export type StateKey = keyof ClientState;
export type Listener = (state: Readonly<ClientState>, changed: ReadonlySet<StateKey>) => void;

// How long a local edit wins over server state that may predate it.
export const kLocalEditHoldMs = 750;
export const kMaxListedJobs = 8;

export function initialState(): ClientState {
  return {
    connection: "connecting",
    sessionId: "",
    token: "",
    role: "",
    serverVersion: "",
    renderer: "",
    dataset: null,
    scene: null,
    camera: defaultCamera(),
    activeView: 0,
    selectedChannel: 0,
    quality: { fps: 0, latencyMs: null, kilobytesPerFrame: 0, kilobitsPerSecond: 0, tier: "—", width: 0, height: 0, renderMs: 0, encodeMs: 0, roundTripMs: null },
    error: null,
    datasets: null,
    datasetsTruncated: false,
    shownTimepoint: 0,
    clientId: 0,
    presence: null,
    viewQuality: null,
    histograms: [],
    histogramLog: true,
    probe: null,
    probeEnabled: true,
    jobs: [],
  };
}

export interface WelcomeData {
  sessionId: string;
  token: string;
  role: string;
  serverVersion: string;
  renderer: string;
  dataset: DatasetInfo;
  scene: SceneSnapshot;
  clientId?: number;
}

export class ClientStore {
  private current: ClientState = initialState();
  private readonly listeners = new Set<Listener>();
  private readonly channelEditedAt = new Map<number, number>();
  private viewEditedAt = -Infinity;
  private cameraEditedAt = -Infinity;
  private timeEditedAt = -Infinity;
  private groupsEditedAt = -Infinity;

  get state(): Readonly<ClientState> {
    return this.current;
  }

  subscribe(listener: Listener): () => void {
    this.listeners.add(listener);
    return () => this.listeners.delete(listener);
  }

  setConnection(connection: ConnectionStatus): void {
    this.patch({ connection });
  }

  applyWelcome(w: WelcomeData): void {
    this.channelEditedAt.clear();
    this.viewEditedAt = -Infinity;
    this.cameraEditedAt = -Infinity;
    const selected = Math.min(this.current.selectedChannel, Math.max(0, w.scene.channels.length - 1));
    this.patch({
      sessionId: w.sessionId,
      token: w.token,
      role: w.role,
      serverVersion: w.serverVersion,
      renderer: w.renderer,
      dataset: w.dataset,
      scene: w.scene,
      camera: cloneCamera(w.scene.camera),
      activeView: 0,
      selectedChannel: selected,
      error: null,
      clientId: w.clientId ?? 0,
      presence: null,
      histograms: [],
      probe: null,
      jobs: [],
    });
  }

  // Server truth, except where a local edit is younger than kLocalEditHoldMs.
  applySceneState(scene: SceneSnapshot, nowMs: number): void {
    const local = this.current.scene;
    const merged: SceneSnapshot = { ...scene, channels: scene.channels.map((c) => ({ ...c, color: { ...c.color } })) };
    if (local !== null) {
      merged.channels.forEach((_, i) => {
        const editedAt = this.channelEditedAt.get(i);
        const mine = local.channels[i];
        if (editedAt !== undefined && nowMs - editedAt < kLocalEditHoldMs && mine !== undefined) merged.channels[i] = mine;
      });
      if (nowMs - this.viewEditedAt < kLocalEditHoldMs) {
        Object.assign(merged, withView(merged, this.current.activeView, { view: viewOf(local, this.current.activeView).view }));
      }
      if (nowMs - this.groupsEditedAt < kLocalEditHoldMs && local.groups !== undefined) merged.groups = local.groups;
      if (nowMs - this.timeEditedAt < kLocalEditHoldMs) {
        merged.timepoint = local.timepoint;
        if (local.playback !== undefined) merged.playback = local.playback;
      }
    }
    const changes: Partial<ClientState> = { scene: merged };
    // A layout with fewer views: back to view 0.
    let active = this.current.activeView;
    if (active >= viewCount(sceneLayout(merged)) || viewOf(merged, active).camera.viewId !== active) {
      active = 0;
      changes.activeView = 0;
      this.cameraEditedAt = -Infinity;
    }
    // An independent client keeps its own camera; the shared one stays in `scene`.
    if (nowMs - this.cameraEditedAt >= kLocalEditHoldMs && !this.independent) {
      changes.camera = cloneCamera(viewOf(scene, active).camera);
    }
    this.patch(changes);
  }

  // Returns the full new parameters of that channel (SetChannelParams replaces them whole), or
  // null when there is no such channel.
  editChannel(index: number, change: Partial<ChannelParams>, nowMs: number): ChannelParams | null {
    const scene = this.current.scene;
    const old = scene?.channels[index];
    if (scene === null || old === undefined) return null;
    const params: ChannelParams = { ...old, ...change, color: { ...(change.color ?? old.color) } };
    // Keep the threshold window ordered whichever end moved, as the server requires.
    if (change.lowThreshold !== undefined && params.lowThreshold > params.highThreshold) params.highThreshold = params.lowThreshold;
    if (change.highThreshold !== undefined && params.highThreshold < params.lowThreshold) params.lowThreshold = params.highThreshold;
    const channels = scene.channels.slice();
    channels[index] = params;
    this.channelEditedAt.set(index, nowMs);
    this.patch({ scene: { ...scene, channels } });
    return params;
  }

  // Edits the active view (SetViewParams addresses it by the camera's viewId).
  editView(change: Partial<ViewParams>, nowMs: number): ViewParams | null {
    const scene = this.current.scene;
    if (scene === null) return null;
    const old = viewOf(scene, this.current.activeView).view;
    const view: ViewParams = { ...old, ...change, background: { ...(change.background ?? old.background) } };
    this.viewEditedAt = nowMs;
    this.patch({ scene: withView(scene, this.current.activeView, { view }) });
    return view;
  }

  // Optimistic SetGroups (the server validates the whole list and answers with the scene).
  editGroups(groups: ChannelGroup[], nowMs: number): ChannelGroup[] | null {
    const scene = this.current.scene;
    if (scene === null) return null;
    this.groupsEditedAt = nowMs;
    this.patch({ scene: { ...scene, groups } });
    return groups;
  }

  // The parameters of the active view (view 0 without a scene's extra views).
  get activeViewParams(): ViewParams | null {
    const scene = this.current.scene;
    return scene === null ? null : viewOf(scene, this.current.activeView).view;
  }

  // Makes view `index` of the layout the one input goes to; its camera becomes the local one.
  setActiveView(index: number): void {
    const scene = this.current.scene;
    if (scene === null || index === this.current.activeView) return;
    if (index < 0 || index >= viewCount(sceneLayout(scene))) return;
    const target = viewOf(scene, index);
    if (target.camera.viewId !== index) return;  // the scene has not caught up with the layout yet
    this.cameraEditedAt = -Infinity;
    this.viewEditedAt = -Infinity;
    this.patch({ activeView: index, camera: cloneCamera(target.camera) });
  }

  setCamera(camera: CameraState, nowMs: number): void {
    this.cameraEditedAt = nowMs;
    this.patch({ camera: cloneCamera(camera) });
  }

  selectChannel(index: number): void {
    const count = this.current.scene?.channels.length ?? 0;
    if (index < 0 || index >= count || index === this.current.selectedChannel) return;
    this.patch({ selectedChannel: index });
  }

  // True while this client looks around on its own camera.
  get independent(): boolean {
    return self(this.current.presence, this.current.clientId)?.independent ?? false;
  }

  // The server's presence list; our own entry carries our current role (hand-over changes it).
  applyPresence(presence: PresenceState): void {
    const wasIndependent = this.independent;
    const mine = self(presence, this.current.clientId);
    const changes: Partial<ClientState> = { presence };
    if (mine !== null && mine.role !== "" && mine.role !== (this.current.role as RoleName)) changes.role = mine.role;
    // Back to following: show the shared camera at once.
    if (wasIndependent && mine !== null && !mine.independent && this.current.scene !== null) {
      changes.camera = cloneCamera(viewOf(this.current.scene, this.current.activeView).camera);
      this.cameraEditedAt = -Infinity;
    }
    this.patch(changes);
  }

  setViewQuality(viewQuality: QualitySettings): void {
    this.patch({ viewQuality });
  }

  setQuality(quality: QualityState): void {
    this.patch({ quality });
  }

  showError(code: string, message: string, nowMs: number): void {
    this.patch({ error: { level: "error", code, message, atMs: nowMs } });
  }

  // A short confirmation in the same place (e.g. "link copied"); not an error.
  showInfo(message: string, nowMs: number): void {
    this.patch({ error: { level: "info", code: "", message, atMs: nowMs } });
  }

  clearError(): void {
    if (this.current.error !== null) this.patch({ error: null });
  }

  // ---- datasets and time ----

  setDatasetList(entries: DatasetEntry[], truncated: boolean): void {
    this.patch({ datasets: entries, datasetsTruncated: truncated });
  }

  // The session switched datasets (OpenDataset by anyone): the new data and its fresh scene
  // replace everything, like a Welcome.
  applyDatasetChange(dataset: DatasetInfo, scene: SceneSnapshot): void {
    this.channelEditedAt.clear();
    this.viewEditedAt = -Infinity;
    this.cameraEditedAt = -Infinity;
    this.timeEditedAt = -Infinity;
    const selected = Math.min(this.current.selectedChannel, Math.max(0, scene.channels.length - 1));
    // The old dataset's histograms and probe reading do not describe the new one (the server
    // sends the new histograms once its first timepoint is shown).
    this.patch({
      dataset,
      scene,
      camera: cloneCamera(scene.camera),
      activeView: 0,
      selectedChannel: selected,
      shownTimepoint: scene.timepoint,
      histograms: [],
      probe: null,
    });
  }

  setShownTimepoint(timepoint: number): void {
    if (timepoint !== this.current.shownTimepoint) this.patch({ shownTimepoint: timepoint });
  }

  // Optimistic seek; returns the clamped timepoint to send, or null without a dataset.
  seek(timepoint: number, nowMs: number): number | null {
    const scene = this.current.scene;
    const count = this.current.dataset?.timepointCount ?? 0;
    if (scene === null || count < 1) return null;
    const t = Math.min(Math.max(Math.round(timepoint), 0), count - 1);
    this.timeEditedAt = nowMs;
    this.patch({ scene: { ...scene, timepoint: t } });
    return t;
  }

  // Optimistic playback change; returns the full playback state to send (fps clamped 0.1..60).
  editPlayback(change: Partial<Playback>, nowMs: number): Playback | null {
    const scene = this.current.scene;
    if (scene === null) return null;
    const old = scene.playback ?? { playing: false, fps: 10, loop: true };
    const merged = { ...old, ...change };
    const playback: Playback = { ...merged, fps: Math.min(Math.max(Number.isFinite(merged.fps) ? merged.fps : old.fps, 0.1), 60) };
    this.timeEditedAt = nowMs;
    this.patch({ scene: { ...scene, playback } });
    return playback;
  }

  // ---- web workbench (issue #7) ----

  setHistogram(h: HistogramData): void {
    const histograms = this.current.histograms.slice();
    while (histograms.length <= h.channelIndex) histograms.push(null);
    histograms[h.channelIndex] = h;
    this.patch({ histograms });
  }

  setHistogramLog(histogramLog: boolean): void {
    this.patch({ histogramLog });
  }

  setProbe(probe: ProbeReading | null): void {
    this.patch({ probe });
  }

  setProbeEnabled(probeEnabled: boolean): void {
    this.patch(probeEnabled ? { probeEnabled } : { probeEnabled, probe: null });
  }

  // A JobProgress: the job is added or updated; finished jobs stay listed (with their outcome)
  // until dismissed, at most kMaxListedJobs of them.
  updateJob(job: JobInfo): void {
    const old = this.current.jobs.find((j) => j.jobId === job.jobId);
    const jobs = this.current.jobs.filter((j) => j.jobId !== job.jobId);
    // A download attached by MovieReady (which comes before the final progress) stays.
    jobs.push(old?.download !== undefined && job.download === undefined ? { ...job, download: old.download } : job);
    jobs.sort((a, b) => a.jobId - b.jobId);
    while (jobs.length > kMaxListedJobs) {
      const finished = jobs.findIndex((j) => j.done);
      jobs.splice(finished >= 0 ? finished : 0, 1);
    }
    this.patch({ jobs });
  }

  // Attach a download to a job (MovieReady).
  setJobDownload(jobId: number, download: { url: string; fileName: string }): void {
    const jobs = this.current.jobs.map((j) => (j.jobId === jobId ? { ...j, download } : j));
    this.patch({ jobs });
  }

  dismissJob(jobId: number): void {
    this.patch({ jobs: this.current.jobs.filter((j) => j.jobId !== jobId) });
  }

  private patch(changes: Partial<ClientState>): void {
    this.current = { ...this.current, ...changes };
    const changed = new Set(Object.keys(changes) as StateKey[]);
    for (const listener of [...this.listeners]) listener(this.current, changed);
  }
}
