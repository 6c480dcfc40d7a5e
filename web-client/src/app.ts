// Wires the pieces together: connection ⇄ store ⇄ UI, input → camera → coalesced messages,
// frames → canvas + acks + stats. Each piece owns its own job; this file only connects them.
import {
  cloneCamera,
  dragToOrbitAngles,
  orbit,
  pan,
  standardCamera,
  viewHeightAtTarget,
  zoom,
  type CameraState,
  type Projection,
  type StandardView,
} from "./camera";
import { ServerConnection } from "./connection";
import { FrameView } from "./frame_view";
import { PointerGestures, type GestureAction, type PointerSample } from "./gestures";
import { commandForKey, type Command } from "./keyboard";
import { debounce, LatestPerKey } from "./outbound";
import { HelpCard, Overlay } from "./overlay";
import {
  cameraToProto,
  channelToProto,
  datasetExtentUm,
  datasetFromProto,
  datasetListFromProto,
  pb,
  playbackToProto,
  qualityTierName,
  sceneFromProto,
  u64,
  groupsToProto,
  viewLayoutMessage,
  viewToProto,
  type ChannelParams,
  type Playback,
  type ViewParams,
} from "./protocol";
import { readSession, webSocketUrl, withoutSession, withSession, type SessionCredentials } from "./session_url";
import { FrameRateMeter, InputLatencyMeter } from "./stats";
import { ClientStore } from "./store";
import { DatasetBrowser } from "./ui/dataset_browser";
import { WorkbenchPanel } from "./ui/panels";
import { LabelsController } from "./ui/labels_controller";
import { TimeControls } from "./ui/time_controls";
import { actionMessage, mayMoveCamera, presenceFromProto, qualityFromProto, settingsMessage, type QualitySettings, type RoleName } from "./presence";
import { PresencePanel } from "./ui/presence_panel";
import { QualityPanel } from "./ui/quality_panel";
import { SelectionController } from "./ui/selection_controller";
import { RenderPanel } from "./ui/render_panel";
import { ViewLayoutPanel } from "./ui/view_layout_panel";
import { deviceViewport, sameSize, type PixelSize } from "./viewport";
import { sceneLayout, viewAtPixel, viewTile, type Tile, type ViewLayout } from "./views";
import { WorkbenchFeatures } from "./workbench";

const kProtocolVersion = 1;
const kResizeDebounceMs = 150;
const kQualityRefreshMs = 250;
const kPingIntervalMs = 2000;
const kKeyOrbitRad = (5 * Math.PI) / 180;
const kKeyZoom = 1.15;

type Outbound =
  | { kind: "camera"; camera: CameraState }
  | { kind: "channel"; index: number; params: ChannelParams }
  | { kind: "view"; view: ViewParams; camera: CameraState }
  | { kind: "seek"; timepoint: number }
  | { kind: "playback"; playback: Playback };

export interface AppElements {
  app: HTMLElement;
  panel: HTMLElement;
  canvas: HTMLCanvasElement;
  quality: HTMLElement;
  scaleBar: HTMLElement;
  connection: HTMLElement;
  toast: HTMLElement;
  help: HTMLElement;
  panelToggle: HTMLButtonElement;
}

export class FluocastApp {
  private readonly store = new ClientStore();
  private readonly frames: FrameView;
  private readonly connection: ServerConnection;
  private readonly gestures = new PointerGestures();
  private readonly frameRate = new FrameRateMeter();
  private readonly latency = new InputLatencyMeter();
  private readonly outbound: LatestPerKey<Outbound>;
  private readonly overlay: Overlay;
  private readonly help: HelpCard;
  private readonly labels: LabelsController;
  private readonly workbench: WorkbenchFeatures;
  private credentials: SessionCredentials | null;
  private welcomed = false;
  private viewport: PixelSize | null = null;
  private helloViewport: PixelSize | null = null;
  private roundTripMs: number | null = null;
  private lastFrame: { tier: string; width: number; height: number; renderMs: number; encodeMs: number; level: number } | null = null;
  private readonly selection: SelectionController;
  private readonly views: ViewLayoutPanel;

  constructor(private readonly dom: AppElements) {
    this.frames = new FrameView(dom.canvas);
    this.credentials = readSession(location.href);
    this.connection = new ServerConnection(webSocketUrl(location.href), {
      onOpen: () => this.onOpen(),
      onMessage: (m) => this.onMessage(m),
      onClose: (retryMs) => this.onClose(retryMs),
      onProtocolError: (detail) => this.store.showError("protocol", detail, performance.now()),
    });
    this.outbound = new LatestPerKey<Outbound>((run) => requestAnimationFrame(run), (_, item) => this.deliver(item));
    this.overlay = new Overlay(dom.quality, dom.scaleBar, dom.connection, dom.toast, dom.canvas, () => this.store.clearError());
    this.help = new HelpCard(dom.help);
    const panel = new WorkbenchPanel(dom.panel, this.panelActions(), () => this.store.state);
    this.labels = new LabelsController({
      send: (m) => {
        if (this.welcomed) this.connection.send(m);
      },
      changeCamera: (c) => this.changeCamera(c),
      state: () => this.store.state,
      showError: (m) => this.store.showError("invalid_argument", m, performance.now()),
    });
    dom.panel.append(this.labels.element);
    const time = new TimeControls(dom.panel, this.timeActions(), () => this.store.state);
    const browser = new DatasetBrowser(dom.panel, this.browserActions());
    const people = new PresencePanel({
      participant: (action, clientId) => this.connection.send(actionMessage(action, clientId)),
      takeControl: () => this.connection.send({ takeControl: {} }),
      setIndependent: (independent) => this.connection.send({ setFollow: { independent } }),
    });
    const quality = new QualityPanel({ changeQuality: (change) => this.changeViewQuality(change) });
    dom.panel.append(people.element, quality.element);
    this.views = new ViewLayoutPanel(dom.canvas.parentElement ?? dom.app, dom.canvas, {
      setLayout: (change) => {
        if (this.welcomed) this.sendInput(viewLayoutMessage(change));
      },
    });
    dom.panel.append(this.views.element);
    const render = new RenderPanel(
      {
        editView: (change) => this.editView(change),
        editChannel: (index, change) => this.editChannel(index, change),
        setGroups: (groups) => {
          const sent = this.store.editGroups(groups, performance.now());
          if (sent !== null && this.welcomed) this.sendInput({ setGroups: { groups: groupsToProto(sent) } });
        },
      },
      () => this.store.state,
    );
    dom.panel.append(render.element);
    this.selection = new SelectionController({
      panel: dom.panel,
      canvas: dom.canvas,
      send: (m) => this.sendInput(m),
      state: () => this.store.state,
      camera: () => cameraToProto(this.store.state.camera),
      viewport: () => this.viewport ?? this.measureViewport(),
      info: (text) => this.store.showInfo(text, performance.now()),
    });
    this.store.subscribe((state, changed) => {
      panel.render(state, changed);
      people.render(state, changed);
      quality.render(state, changed);
      this.overlay.render(state, changed);
      this.selection.render(state);
      this.views.render(state, changed, this.store.independent);
      render.render(state, changed);
      if (["role", "dataset", "scene", "selectedChannel"].some((k) => changed.has(k as keyof typeof state))) this.labels.refresh();
      time.render(state, changed);
      browser.render(state, changed);
      this.workbench.render(state, changed);
    });
    this.workbench = new WorkbenchFeatures({
      store: this.store,
      canvas: dom.canvas,
      stage: dom.canvas.parentElement ?? dom.app,
      panel: dom.panel,
      send: (m) => (this.welcomed ? this.connection.send(m) : null),
      nowMs: () => performance.now(),
    });
  }

  start(): void {
    this.bindInput();
    this.bindResize();
    if (window.innerWidth < 900) this.setPanelVisible(false);
    setInterval(() => this.refreshQuality(), kQualityRefreshMs);
    setInterval(() => {
      if (this.welcomed) this.connection.send({ ping: { clientTimeMs: Date.now() } });
    }, kPingIntervalMs);
    this.connection.connect();
  }

  // ---- connection ----

  private onOpen(): void {
    this.welcomed = false;
    this.frames.resetSequence();
    this.store.setConnection("connecting");
    const size = this.measureViewport();
    this.helloViewport = size;
    this.connection.send({
      hello: {
        sessionId: this.credentials?.sessionId ?? "",
        token: this.credentials?.token ?? "",
        clientName: "fluocast-web",
        protocolVersion: kProtocolVersion,
        viewport: { viewId: 0, width: size.width, height: size.height },
      },
    });
  }

  private onClose(retryMs: number): void {
    this.welcomed = false;
    this.outbound.clear();
    this.workbench.onDisconnect();
    this.store.setConnection("closed");
    this.dom.connection.textContent = `disconnected — reconnecting in ${(retryMs / 1000).toFixed(1)} s`;
  }

  private onMessage(message: pb.ServerMessage): void {
    switch (message.msg) {
      case "welcome":
        if (message.welcome) this.onWelcome(message.welcome);
        break;
      case "frame":
        if (message.frame) void this.onFrame(message.frame);
        break;
      case "sceneState":
        if (message.sceneState?.dataset && message.sceneState.scene) {
          this.store.applyDatasetChange(datasetFromProto(message.sceneState.dataset), sceneFromProto(message.sceneState.scene));
        } else if (message.sceneState?.scene) {
          this.store.applySceneState(sceneFromProto(message.sceneState.scene), performance.now());
        }
        break;
      case "datasetList": {
        const list = datasetListFromProto(message.datasetList);
        this.store.setDatasetList(list.entries, list.truncated);
        break;
      }
      case "selectionState":
        if (message.selectionState) this.selection.onSelectionState(message.selectionState);
        break;
      case "selectionExport":
        if (message.selectionExport) this.selection.onExport(message.selectionExport);
        break;
      case "error":
        if (message.error) this.onError(message.error);
        break;
      case "pong":
        if (message.pong) this.roundTripMs = Math.max(0, Date.now() - u64(message.pong.clientTimeMs));
        break;
      case "presence":
        if (message.presence) this.store.applyPresence(presenceFromProto(message.presence));
        break;
      case "clientSettings":
        if (message.clientSettings) this.store.setViewQuality(qualityFromProto(message.clientSettings));
        break;
      default:
        this.labels.onMessage(message);
        this.workbench.onMessage(message);
        break;
    }
  }

  private onWelcome(w: pb.IWelcome): void {
    const roleNames: Record<number, string> = { 1: "owner", 2: "controller", 3: "viewer" };
    this.credentials = { sessionId: w.sessionId ?? "", token: w.token ?? "" };
    this.store.applyWelcome({
      sessionId: this.credentials.sessionId,
      token: this.credentials.token,
      role: roleNames[w.role ?? 0] ?? "",
      serverVersion: w.serverVersion ?? "",
      renderer: w.renderer ?? "",
      dataset: datasetFromProto(w.dataset),
      scene: sceneFromProto(w.scene),
      clientId: u64(w.clientId),
    });
    history.replaceState(history.state, "", withSession(location.href, this.credentials));
    this.welcomed = true;
    this.connection.markHealthy();
    this.store.setConnection("open");
    // Hello carried the viewport; send another only if the canvas changed meanwhile.
    this.viewport = this.helloViewport;
    this.sendViewport();
    this.connection.send({ listDatasets: {} });
  }

  private onError(e: pb.IError): void {
    const code = e.code ?? "";
    this.workbench.onError(u64(e.requestSeq));
    this.store.showError(code, e.message || "the server reported an error", performance.now());
    if (!this.welcomed && this.credentials !== null) {
      // The URL's session could not be joined (expired, wrong token, server restarted): start a
      // fresh session instead of retrying the same credentials forever.
      this.credentials = null;
      history.replaceState(history.state, "", withoutSession(location.href));
      this.connection.reconnectNow();
    }
  }

  private async onFrame(frame: pb.IFrame): Promise<void> {
    const viewId = frame.viewId ?? 0;
    const seq = u64(frame.seq);
    const jpeg = frame.jpeg ?? new Uint8Array();
    try {
      // One view per session for now (the protocol allows more): other views are acked, not drawn.
      const mime = frame.codec === pb.FrameCodec.FRAME_CODEC_PNG ? "image/png" : "image/jpeg";
      const drawn = viewId === 0 && (await this.frames.present(jpeg, seq, mime));
      if (drawn) {
        this.store.setShownTimepoint(frame.timepoint ?? 0);
        const now = performance.now();
        this.frameRate.record(now, jpeg.byteLength);
        this.latency.onFrame(u64(frame.inputSeq), now);
        const tier = qualityTierName(frame.tier);
        // Exposed for automation: the e2e tests wait for the still tier before comparing images.
        this.dom.canvas.dataset["tier"] = tier;
        this.dom.canvas.dataset["renderMs"] = String(Math.round(frame.renderMs ?? 0));
        this.lastFrame = {
          tier,
          width: frame.width ?? 0,
          height: frame.height ?? 0,
          renderMs: frame.renderMs ?? 0,
          encodeMs: frame.encodeMs ?? 0,
          level: frame.resolutionLevel ?? 0,
        };
      }
    } catch {
      this.store.showError("bad_frame", "a frame could not be decoded", performance.now());
    } finally {
      // Ack even undecodable frames: the server allows only 2 in flight.
      this.connection.send({ frameAck: { viewId, seq } });
    }
  }

  private refreshQuality(): void {
    const now = performance.now();
    const f = this.lastFrame;
    this.store.setQuality({
      fps: this.frameRate.framesPerSecond(now),
      latencyMs: this.latency.medianMs(),
      kilobytesPerFrame: this.frameRate.kilobytesPerFrame(now),
      kilobitsPerSecond: this.frameRate.kilobitsPerSecond(now),
      tier: f?.tier ?? "—",
      width: f?.width ?? 0,
      height: f?.height ?? 0,
      renderMs: f?.renderMs ?? 0,
      encodeMs: f?.encodeMs ?? 0,
      roundTripMs: this.roundTripMs,
      resolutionLevel: f?.level ?? 0,
    });
  }

  // ---- outbound ----

  private sendInput(message: Omit<pb.IClientMessage, "seq">): void {
    const seq = this.connection.send(message);
    if (seq !== null) this.latency.recordInput(seq, performance.now());
  }

  private deliver(item: Outbound): void {
    if (!this.welcomed) return;
    switch (item.kind) {
      case "camera":
        this.sendInput({ camera: cameraToProto(item.camera) });
        break;
      case "channel":
        this.sendInput({ setChannelParams: { channelIndex: item.index, params: channelToProto(item.params) } });
        break;
      case "view":
        this.sendInput({ setViewParams: { params: viewToProto(item.view, item.camera) } });
        break;
      case "seek":
        this.sendInput({ setTimepoint: { timepoint: item.timepoint } });
        break;
      case "playback":
        this.sendInput({ playback: playbackToProto(item.playback) });
        break;
    }
  }

  private measureViewport(): PixelSize {
    return deviceViewport(this.dom.canvas.clientWidth, this.dom.canvas.clientHeight, window.devicePixelRatio);
  }

  private sendViewport(): void {
    const size = this.measureViewport();
    this.frames.resizeBuffer(size.width, size.height);
    this.overlay.onResize(this.store.state);
    this.views.layoutTiles(this.inputLayout(), this.store.state.activeView);
    if (!this.welcomed || sameSize(this.viewport, size)) return;
    this.viewport = size;
    this.sendInput({ viewport: { viewId: 0, width: size.width, height: size.height } });
  }

  private changeCamera(camera: CameraState): void {
    const s = this.store.state;
    // The server refuses camera moves from viewers and, while someone presents, from the others.
    if (!mayMoveCamera(s.role as RoleName, this.store.independent, s.presence?.presenterId ?? 0, s.clientId)) return;
    this.store.setCamera(camera, performance.now());
    this.outbound.put("camera", { kind: "camera", camera: this.store.state.camera });
  }

  // ---- input ----

  // SPEC §3 views: the layout input is routed by (one view while looking around independently:
  // the server renders only view 0 for this client then).
  private inputLayout(): ViewLayout {
    return this.store.independent ? "single" : sceneLayout(this.store.state.scene);
  }

  // The active view's tile in CSS pixels of the canvas.
  private activeTile(): Tile {
    const canvas = this.dom.canvas;
    const layout = this.inputLayout();
    return viewTile(layout, layout === "single" ? 0 : this.store.state.activeView, canvas.clientWidth, canvas.clientHeight);
  }

  // Input at (clientX, clientY) goes to the view under it.
  private activateViewAt(clientX: number, clientY: number): void {
    const layout = this.inputLayout();
    if (layout === "single") return;
    const rect = this.dom.canvas.getBoundingClientRect();
    this.store.setActiveView(
      viewAtPixel(layout, this.dom.canvas.clientWidth, this.dom.canvas.clientHeight, clientX - rect.left, clientY - rect.top),
    );
  }

  private applyGesture(action: GestureAction): void {
    const heightPx = Math.max(this.activeTile().height, 1);
    const camera = this.store.state.camera;
    switch (action.kind) {
      case "orbit": {
        const { yaw, pitch } = dragToOrbitAngles(action.dxPx, action.dyPx, heightPx);
        this.changeCamera(orbit(camera, yaw, pitch));
        break;
      }
      case "pan":
        this.changeCamera(pan(camera, action.dxPx / heightPx, action.dyPx / heightPx));
        break;
      case "zoom":
        this.changeCamera(zoom(camera, action.factor));
        break;
    }
  }

  private bindInput(): void {
    const canvas = this.dom.canvas;
    const sample = (e: PointerEvent): PointerSample => ({
      id: e.pointerId,
      x: e.clientX,
      y: e.clientY,
      button: e.button,
      shiftKey: e.shiftKey,
      ctrlKey: e.ctrlKey,
      pointerType: e.pointerType,
    });
    canvas.addEventListener("pointerdown", (e) => {
      canvas.setPointerCapture(e.pointerId);
      canvas.focus({ preventScroll: true });
      e.preventDefault();
      if (this.selection.pointerDown(e)) return; // paint mode: the stroke, not the camera
      if (!this.gestures.active) this.activateViewAt(e.clientX, e.clientY); // a second finger stays in the view
      this.gestures.down(sample(e));
    });
    canvas.addEventListener("pointermove", (e) => {
      if (this.selection.pointerMove(e)) return;
      const events = typeof e.getCoalescedEvents === "function" ? e.getCoalescedEvents() : [];
      for (const ev of events.length > 0 ? events : [e]) {
        for (const action of this.gestures.move(sample(ev))) this.applyGesture(action);
      }
    });
    const end = (e: PointerEvent) => {
      if (!this.selection.pointerUp(e)) this.gestures.up(e.pointerId);
    };
    canvas.addEventListener("pointerup", end);
    canvas.addEventListener("pointercancel", end);
    canvas.addEventListener("lostpointercapture", end);
    canvas.addEventListener("contextmenu", (e) => e.preventDefault());
    canvas.addEventListener(
      "wheel",
      (e) => {
        e.preventDefault();
        this.activateViewAt(e.clientX, e.clientY);
        this.applyGesture(PointerGestures.wheel(e.deltaY, e.deltaMode));
      },
      { passive: false },
    );
    window.addEventListener("keydown", (e) => {
      if (this.help.visible) return;
      const target = e.target instanceof HTMLElement ? e.target : null;
      const editable = target !== null && (target.isContentEditable || ["INPUT", "SELECT", "TEXTAREA"].includes(target.tagName));
      if (this.selection.key(e, editable)) {
        e.preventDefault();
        return;
      }
      const command = commandForKey({ key: e.key, ctrlKey: e.ctrlKey, metaKey: e.metaKey, altKey: e.altKey, targetIsEditable: editable });
      if (command === null) return;
      // Buttons keep Space/Enter; everything else is ours.
      e.preventDefault();
      this.run(command);
    });
    this.dom.panelToggle.addEventListener("click", () => this.setPanelVisible(this.dom.app.classList.contains("panel-hidden")));
  }

  private bindResize(): void {
    const debounced = debounce(() => this.sendViewport(), kResizeDebounceMs);
    new ResizeObserver(debounced).observe(this.dom.canvas);
    window.addEventListener("resize", debounced);
    // Moving the window to a screen with another pixel ratio changes the render size too.
    const watchPixelRatio = () => {
      matchMedia(`(resolution: ${window.devicePixelRatio}dppx)`).addEventListener(
        "change",
        () => {
          debounced();
          watchPixelRatio();
        },
        { once: true },
      );
    };
    watchPixelRatio();
  }

  private setPanelVisible(visible: boolean): void {
    this.dom.app.classList.toggle("panel-hidden", !visible);
    this.dom.panelToggle.setAttribute("aria-expanded", String(visible));
  }

  // ---- commands (keyboard and panel) ----

  private run(command: Command): void {
    const camera = this.store.state.camera;
    const views: Partial<Record<Command, StandardView>> = {
      "view-top": "top",
      "view-bottom": "bottom",
      "view-front": "front",
      "view-back": "back",
      "view-left": "left",
      "view-right": "right",
      "reset-view": "top",
    };
    if (this.workbench.run(command)) return;
    const standard = views[command];
    if (standard !== undefined) {
      this.standardView(standard);
      return;
    }
    switch (command) {
      case "help":
        this.help.toggle();
        break;
      case "toggle-panel":
        this.setPanelVisible(this.dom.app.classList.contains("panel-hidden"));
        break;
      case "toggle-mode":
        this.editView({ mode: this.store.activeViewParams?.mode === "mip" ? "dvr" : "mip" });
        break;
      case "toggle-projection":
        this.setProjection(camera.projection === "perspective" ? "orthographic" : "perspective");
        break;
      case "orbit-left":
        this.changeCamera(orbit(camera, -kKeyOrbitRad, 0));
        break;
      case "orbit-right":
        this.changeCamera(orbit(camera, kKeyOrbitRad, 0));
        break;
      case "orbit-up":
        this.changeCamera(orbit(camera, 0, -kKeyOrbitRad));
        break;
      case "orbit-down":
        this.changeCamera(orbit(camera, 0, kKeyOrbitRad));
        break;
      case "zoom-in":
        this.changeCamera(zoom(camera, kKeyZoom));
        break;
      case "zoom-out":
        this.changeCamera(zoom(camera, 1 / kKeyZoom));
        break;
      case "next-channel":
        this.store.selectChannel(this.store.state.selectedChannel + 1);
        break;
      case "previous-channel":
        this.store.selectChannel(this.store.state.selectedChannel - 1);
        break;
      case "toggle-channel": {
        const i = this.store.state.selectedChannel;
        const c = this.store.state.scene?.channels[i];
        if (c !== undefined) this.editChannel(i, { visible: !c.visible });
        break;
      }
      case "save-image":
        this.saveImage();
        break;
      case "copy-link":
        void this.copyLink();
        break;
      default:
        break;
    }
  }

  private panelActions() {
    return {
      editChannel: (index: number, change: Partial<ChannelParams>) => this.editChannel(index, change),
      selectChannel: (index: number) => this.store.selectChannel(index),
      editView: (change: Partial<ViewParams>) => this.editView(change),
      setProjection: (p: Projection) => this.setProjection(p),
      standardView: (v: StandardView) => this.standardView(v),
      saveImage: () => this.saveImage(),
      copyLink: () => void this.copyLink(),
    };
  }

  private timeActions() {
    return {
      seek: (timepoint: number) => {
        const t = this.store.seek(timepoint, performance.now());
        if (t !== null) this.outbound.put("seek", { kind: "seek", timepoint: t });
      },
      setPlayback: (change: Partial<Playback>) => {
        const playback = this.store.editPlayback(change, performance.now());
        if (playback !== null) this.outbound.put("playback", { kind: "playback", playback });
      },
    };
  }

  private browserActions() {
    return {
      refresh: () => {
        if (this.welcomed) this.connection.send({ listDatasets: {} });
      },
      open: (path: string) => {
        if (this.welcomed) this.sendInput({ openDataset: { path } });
      },
      cancel: (jobId: number) => {
        if (this.welcomed) this.connection.send({ cancelJob: { jobId } });
      },
    };
  }

  private changeViewQuality(change: Partial<QualitySettings>): void {
    const checked = settingsMessage(change);
    if (checked.ok) this.connection.send({ clientSettings: checked.message });
    else this.store.showError("invalid_argument", checked.error, performance.now());
  }

  private editChannel(index: number, change: Partial<ChannelParams>): void {
    const params = this.store.editChannel(index, change, performance.now());
    if (params !== null) this.outbound.put(`channel:${index}`, { kind: "channel", index, params });
  }

  private editView(change: Partial<ViewParams>): void {
    const view = this.store.editView(change, performance.now());
    // SetViewParams replaces the camera too; a pending Camera message would be older, so drop it.
    if (view !== null) this.outbound.put("view", { kind: "view", view, camera: this.store.state.camera });
  }

  private setProjection(projection: Projection): void {
    const camera = cloneCamera(this.store.state.camera);
    if (camera.projection === projection) return;
    // Keep the framing: the same visible height at the target in both projections.
    const height = viewHeightAtTarget(camera);
    camera.projection = projection;
    if (projection === "perspective") camera.distance = height / 2 / Math.tan(((camera.fovYDeg * Math.PI) / 180) / 2);
    else camera.orthoHeightUm = height;
    this.changeCamera(camera);
  }

  private standardView(view: StandardView): void {
    const dataset = this.store.state.dataset;
    if (dataset === null) return;
    const tile = this.activeTile();
    const aspect = tile.width / Math.max(tile.height, 1);
    const current = this.store.state.camera;
    const camera = standardCamera(view, datasetExtentUm(dataset), aspect, current.projection, current.fovYDeg);
    this.changeCamera({ ...camera, viewId: current.viewId });
  }

  // The lossless path: the server renders a PNG at the Export panel's size (issue #7).
  private saveImage(): void {
    this.workbench.run("save-image");
  }

  private async copyLink(): Promise<void> {
    try {
      await navigator.clipboard.writeText(location.href);
      this.store.showInfo("session link copied", performance.now());
    } catch {
      this.store.showInfo(`session link: ${location.href}`, performance.now());
    }
  }
}
