// The workbench side panel: dataset info, channel list, the selected channel's transfer function,
// render settings, standard views, output and sharing. Every control calls an action; every value
// shown comes from the store (render()).
import { kStandardViews, type Projection, type StandardView } from "../camera";
import { defaultChannelParams, type ChannelMix, type ChannelParams, type Colormap, type RenderMode, type ViewParams } from "../protocol";
import type { ClientState, StateKey } from "../store";
import { viewOf } from "../views";
import { hexToRgb, rgbToHex } from "./color";
import { checkbox, el, radioGroup, section, slider, type CheckControl, type SliderControl } from "./controls";

export interface WorkbenchActions {
  editChannel(index: number, change: Partial<ChannelParams>): void;
  selectChannel(index: number): void;
  editView(change: Partial<ViewParams>): void;
  setProjection(projection: Projection): void;
  standardView(view: StandardView): void;
  saveImage(): void;
  copyLink(): void;
}

type NumericChannelKey = {
  [K in keyof ChannelParams]-?: ChannelParams[K] extends number ? K : never;
}[keyof ChannelParams];

// FluoRender's property-panel knobs, in its order, with the ranges its sliders use (SPEC §2).
export const kChannelSliders: { key: NumericChannelKey; label: string; min: number; max: number; step: number; digits: number }[] = [
  { key: "lowThreshold", label: "Threshold low", min: 0, max: 1, step: 0.001, digits: 3 },
  { key: "highThreshold", label: "Threshold high", min: 0, max: 1, step: 0.001, digits: 3 },
  { key: "softThreshold", label: "Soft edge", min: 0, max: 0.5, step: 0.001, digits: 3 },
  { key: "gamma", label: "Gamma", min: 0.1, max: 5, step: 0.01, digits: 2 },
  { key: "offsetLow", label: "Min (offset)", min: 0, max: 1, step: 0.001, digits: 3 },
  { key: "offsetHigh", label: "Saturation", min: 0, max: 1, step: 0.001, digits: 3 },
  { key: "luminance", label: "Luminance", min: 0, max: 4, step: 0.01, digits: 2 },
  { key: "alpha", label: "Opacity", min: 0, max: 1, step: 0.01, digits: 2 },
  { key: "alphaPower", label: "Alpha power", min: 0.1, max: 4, step: 0.01, digits: 2 },
  { key: "boundaryLow", label: "Boundary", min: 0, max: 1, step: 0.001, digits: 3 },
  { key: "boundaryHigh", label: "Boundary high", min: 0, max: 1, step: 0.001, digits: 3 },
  { key: "boundaryMax", label: "Boundary max", min: 0, max: 1, step: 0.001, digits: 3 },
  { key: "shadingStrength", label: "Shading", min: 0, max: 1, step: 0.01, digits: 2 },
  { key: "shininess", label: "Shininess", min: 0, max: 100, step: 0.5, digits: 1 },
];

interface ChannelRow {
  row: HTMLElement;
  visible: HTMLInputElement;
  color: HTMLInputElement;
  name: HTMLButtonElement;
}

export class WorkbenchPanel {
  private readonly datasetInfo = el("dl", { "data-info": "dataset" });
  private readonly channelList = el("ul", { class: "channel-list", "aria-label": "Channels" });
  private channelRows: ChannelRow[] = [];
  private readonly channelTitle = el("div", { class: "muted", "data-info": "selected-channel" });
  private readonly channelSliders = new Map<NumericChannelKey, SliderControl>();
  private readonly invert: CheckControl;
  private readonly resetChannel: HTMLButtonElement;
  private readonly shading: CheckControl;
  private readonly mode;
  private readonly projection;
  private readonly sampleDistance: SliderControl;
  private readonly depthCue: SliderControl;
  private readonly channelMix;
  private readonly colormap;
  private readonly toneGamma: SliderControl;
  private readonly toneLuminance: SliderControl;
  private readonly clipSliders: { axis: "x" | "y" | "z"; end: "low" | "high"; control: SliderControl }[] = [];
  private readonly background = el("input", { type: "color", id: "background-color", "data-control": "background" });
  private readonly sessionInfo = el("dl", { "data-info": "session" });
  private readonly editable: HTMLFieldSetElement;

  constructor(
    root: HTMLElement,
    private readonly actions: WorkbenchActions,
    private readonly getState: () => Readonly<ClientState>,
  ) {
    const selected = () => this.getState().selectedChannel;
    for (const s of kChannelSliders) {
      this.channelSliders.set(
        s.key,
        slider({ ...s, name: `channel-${s.key}`, onChange: (v) => actions.editChannel(selected(), { [s.key]: v }) }),
      );
    }
    const reset = el("button", { type: "button", "data-control": "channel-reset", title: "Transfer function back to the defaults (colour and visibility kept)" }, ["Reset channel"]);
    reset.addEventListener("click", () => {
      const { visible, color, ...defaults } = defaultChannelParams();
      void visible;
      void color;
      actions.editChannel(selected(), defaults);
    });
    this.resetChannel = reset;
    this.invert = checkbox("Invert", "channel-invert", (v) => actions.editChannel(selected(), { invert: v }));
    this.shading = checkbox("Shading", "channel-shading", (v) => actions.editChannel(selected(), { shading: v }));
    this.mode = radioGroup<RenderMode>("Render mode", "mode", [
      { value: "dvr", label: "DVR" },
      { value: "mip", label: "MIP" },
    ], (mode) => actions.editView({ mode }));
    this.projection = radioGroup<Projection>("Projection", "projection", [
      { value: "orthographic", label: "Orthographic" },
      { value: "perspective", label: "Perspective" },
    ], (p) => actions.setProjection(p));
    this.sampleDistance = slider({
      label: "Step (voxels)", name: "sample-distance", min: 0.1, max: 4, step: 0.05, digits: 2,
      onChange: (v) => actions.editView({ sampleDistanceVoxels: v }),
    });
    this.depthCue = slider({
      label: "Depth cue", name: "depth-cue", min: 0, max: 1, step: 0.01, digits: 2,
      onChange: (v) => actions.editView({ depthCue: v }),
    });
    this.channelMix = radioGroup<ChannelMix>("Channel mix", "channel-mix", [
      { value: "depth", label: "Depth" },
      { value: "composite", label: "Composite" },
      { value: "layered", label: "Layered" },
    ], (channelMix) => actions.editView({ channelMix }));
    this.colormap = radioGroup<Colormap>("Colormap (MIP)", "colormap", [
      { value: "none", label: "Off" },
      { value: "rainbow", label: "Rainbow" },
      { value: "hot", label: "Hot" },
      { value: "cool", label: "Cool" },
      { value: "diverging", label: "Diverging" },
      { value: "monochrome", label: "Mono" },
    ], (colormap) => actions.editView({ colormap }));
    // The active view's parameters (SPEC §3 views: edits go to the view input goes to).
    const view = () => {
      const state = this.getState();
      return state.scene === null ? undefined : viewOf(state.scene, state.activeView).view;
    };
    this.toneGamma = slider({
      label: "View gamma", name: "tone-gamma", min: 0.1, max: 4, step: 0.01, digits: 2,
      onChange: (v) => actions.editView({ toneGamma: v, toneLuminance: view()?.toneLuminance ?? 1 }),
    });
    this.toneLuminance = slider({
      label: "View luminance", name: "tone-luminance", min: 0, max: 1.9, step: 0.01, digits: 2,
      onChange: (v) => actions.editView({ toneGamma: view()?.toneGamma ?? 1, toneLuminance: v }),
    });
    for (const axis of ["x", "y", "z"] as const) {
      for (const end of ["low", "high"] as const) {
        const control = slider({
          label: `Clip ${axis} ${end === "low" ? "min" : "max"}`, name: `clip-${axis}-${end}`, min: 0, max: 1, step: 0.01, digits: 2,
          onChange: (v) => {
            const current = view()?.clip ?? { low: { x: 0, y: 0, z: 0 }, high: { x: 1, y: 1, z: 1 }, rotation: { w: 1, x: 0, y: 0, z: 0 } };
            const clip = { low: { ...current.low }, high: { ...current.high }, rotation: { ...current.rotation } };
            clip[end][axis] = v;
            // Keep the slab non-empty-ordered: the server refuses low > high.
            if (clip.low[axis] > clip.high[axis]) {
              if (end === "low") clip.high[axis] = v;
              else clip.low[axis] = v;
            }
            actions.editView({ clip });
          },
        });
        this.clipSliders.push({ axis, end, control });
      }
    }
    this.background.addEventListener("input", () => {
      const c = hexToRgb(this.background.value);
      if (c !== null) actions.editView({ background: c });
    });

    const viewButtons = kStandardViews.map((v, i) => {
      const b = el("button", { type: "button", "data-control": `view-${v}`, title: `${v} (${i + 1})` }, [v[0]!.toUpperCase() + v.slice(1)]);
      b.addEventListener("click", () => actions.standardView(v));
      return b;
    });
    const save = el("button", { type: "button", "data-control": "save-image", title: "Save image (s)" }, ["Save image (PNG)"]);
    save.addEventListener("click", () => actions.saveImage());
    const copy = el("button", { type: "button", "data-control": "copy-link", title: "Copy session link (l)" }, ["Copy session link"]);
    copy.addEventListener("click", () => actions.copyLink());

    // Viewers may look but not change the scene: one disabled fieldset switches every control off.
    this.editable = el("fieldset", { class: "editable" });
    root.append(el("h1", { class: "sr-only" }, ["fluocast workbench"]), this.editable);
    this.editable.append(
      section("Dataset", "dataset", [this.datasetInfo]),
      section("Channels", "channels", [this.channelList]),
      section("Channel properties", "channel-properties", [
        this.channelTitle,
        ...[...this.channelSliders.values()].map((s) => s.element),
        this.invert.element,
        this.shading.element,
        el("div", { class: "button-row" }, [this.resetChannel]),
      ]),
      section("Render", "render", [
        this.mode.element,
        this.projection.element,
        this.sampleDistance.element,
        this.depthCue.element,
        el("div", { class: "check" }, [this.background, el("label", { for: "background-color" }, ["Background"])]),
      ]),
      section("Channel mix and tone", "tone", [
        this.channelMix.element,
        this.colormap.element,
        this.toneGamma.element,
        this.toneLuminance.element,
      ]),
      section("Clipping", "clipping", this.clipSliders.map((s) => s.control.element)),
      section("View", "view", [el("div", { class: "button-row" }, viewButtons)]),
    );
    root.append(section("Output and sharing", "output", [el("div", { class: "button-row" }, [save, copy]), this.sessionInfo]));
  }

  render(state: Readonly<ClientState>, changed: ReadonlySet<StateKey>): void {
    if (changed.has("dataset") || changed.has("renderer") || changed.has("serverVersion")) this.renderDataset(state);
    if (changed.has("scene") || changed.has("selectedChannel") || changed.has("dataset") || changed.has("activeView")) {
      this.renderScene(state);
    }
    if (changed.has("camera")) this.projection.set(state.camera.projection);
    if (changed.has("sessionId") || changed.has("role")) {
      this.renderSession(state);
      this.editable.disabled = state.role === "viewer";
    }
  }

  private renderDataset(state: Readonly<ClientState>): void {
    const d = state.dataset;
    const rows: [string, string][] = d === null ? [["", "not loaded"]] : [
      ["Name", d.name],
      ["Size", `${d.size.x} × ${d.size.y} × ${d.size.z} voxels`],
      ["Voxel", `${d.voxelSizeUm.x} × ${d.voxelSizeUm.y} × ${d.voxelSizeUm.z} µm${d.voxelSizeFromFile ? "" : " (assumed)"}`],
      ["Type", `${d.dtype}${d.significantBits > 0 ? `, ${d.significantBits} bits` : ""}`],
      ["Channels", String(d.channelCount)],
      ["Time points", String(d.timepointCount)],
      ["Renderer", state.renderer || "—"],
    ];
    this.datasetInfo.replaceChildren(...rows.flatMap(([k, v]) => [el("dt", {}, [k]), el("dd", {}, [v])]));
  }

  private channelName(state: Readonly<ClientState>, index: number): string {
    return state.dataset?.channels[index]?.name || `Channel ${index + 1}`;
  }

  private renderScene(state: Readonly<ClientState>): void {
    const scene = state.scene;
    if (scene === null) return;
    if (this.channelRows.length !== scene.channels.length) this.buildChannelRows(state);
    scene.channels.forEach((c, i) => {
      const row = this.channelRows[i];
      if (row === undefined) return;
      row.visible.checked = c.visible;
      if (document.activeElement !== row.color) row.color.value = rgbToHex(c.color);
      const selected = i === state.selectedChannel;
      row.row.classList.toggle("selected", selected);
      row.name.setAttribute("aria-pressed", String(selected));
      row.name.textContent = this.channelName(state, i);
    });
    const selected = scene.channels[state.selectedChannel];
    if (selected !== undefined) {
      this.channelTitle.textContent = this.channelName(state, state.selectedChannel);
      for (const [key, control] of this.channelSliders) control.set(selected[key]);
      this.invert.set(selected.invert);
      this.shading.set(selected.shading);
    }
    const view = viewOf(scene, state.activeView).view;
    this.mode.set(view.mode);
    this.sampleDistance.set(view.sampleDistanceVoxels);
    this.depthCue.set(view.depthCue);
    this.channelMix.set(view.channelMix ?? "depth");
    this.colormap.set(view.colormap ?? "none");
    this.toneGamma.set(view.toneGamma ?? 1);
    this.toneLuminance.set(view.toneLuminance ?? 1);
    const clip = view.clip;
    for (const { axis, end, control } of this.clipSliders) control.set(clip ? clip[end][axis] : end === "low" ? 0 : 1);
    if (document.activeElement !== this.background) this.background.value = rgbToHex(view.background);
  }

  private buildChannelRows(state: Readonly<ClientState>): void {
    const count = state.scene?.channels.length ?? 0;
    this.channelRows = [];
    for (let i = 0; i < count; ++i) {
      const label = this.channelName(state, i);
      const visible = el("input", { type: "checkbox", "aria-label": `Show ${label}`, "data-control": `channel-${i}-visible` });
      visible.addEventListener("change", () => this.actions.editChannel(i, { visible: visible.checked }));
      const color = el("input", { type: "color", "aria-label": `Colour of ${label}`, "data-control": `channel-${i}-color` });
      color.addEventListener("input", () => {
        const c = hexToRgb(color.value);
        if (c !== null) this.actions.editChannel(i, { color: c });
      });
      const name = el("button", { type: "button", class: "channel-name", "data-control": `channel-${i}-select` }, [label]);
      name.addEventListener("click", () => this.actions.selectChannel(i));
      const row = el("li", { class: "channel-row", "data-channel": String(i) }, [visible, color, name]);
      this.channelRows.push({ row, visible, color, name });
    }
    this.channelList.replaceChildren(...this.channelRows.map((r) => r.row));
  }

  private renderSession(state: Readonly<ClientState>): void {
    const rows: [string, string][] = [
      ["Session", state.sessionId || "—"],
      ["Role", state.role || "—"],
    ];
    this.sessionInfo.replaceChildren(...rows.flatMap(([k, v]) => [el("dt", {}, [k]), el("dd", {}, [v])]));
  }
}
