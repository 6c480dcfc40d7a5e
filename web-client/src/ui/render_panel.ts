// Issue #4 controls beyond the workbench basics: the clip plane set's rotation, align-to-view and
// one-slice mode (SPEC §5); the selected channel's 2D tone and the view's equalization and
// overlays (SPEC §4); the channel-group tree (SPEC §3). Every value shown comes from the store;
// every control calls an action (the app sends SetViewParams / SetChannelParams / SetGroups).
import type { ChannelGroup, ChannelMix, ChannelParams, ClipBox, Overlays, ViewParams } from "../protocol";
import { kSyncAll, kSyncFields } from "../protocol";
import type { ClientState, StateKey } from "../store";
import { viewOf } from "../views";
import { checkbox, el, radioGroup, section, slider, type CheckControl, type SliderControl } from "./controls";
import {
  addGroup,
  alignClipToView,
  cloneClip,
  editGroup,
  eulerToQuat,
  fullClip,
  groupOf,
  kAxes,
  moveChannel,
  oneSliceClip,
  quatToEuler,
  removeGroup,
  sliceOf,
  toggleSync,
  type Axis,
} from "./render_model";

export interface RenderPanelActions {
  editView(change: Partial<ViewParams>): void;
  editChannel(index: number, change: Partial<ChannelParams>): void;
  setGroups(groups: ChannelGroup[]): void;
}

const kMixes: { value: ChannelMix; label: string }[] = [
  { value: "depth", label: "Depth" },
  { value: "composite", label: "Composite" },
  { value: "layered", label: "Layered" },
];

export class RenderPanel {
  readonly element: HTMLFieldSetElement;
  private readonly rotation: Record<Axis, SliderControl>;
  private readonly oneSlice: CheckControl;
  private readonly sliceAxis;
  private readonly sliceIndex: SliderControl;
  private sliceAxisValue: Axis = "z";
  private readonly channelTone: { gamma: SliderControl; luminance: SliderControl; equalization: SliderControl };
  private readonly viewEqualization: SliderControl;
  private readonly overlays: { shading: SliderControl; shadow: SliderControl; shadowDirectionDeg: SliderControl };
  private readonly groupTree = el("div", { class: "group-tree", "data-info": "group-tree" });
  private readonly addGroupButton: HTMLButtonElement;
  private readonly openSync = new Set<number>(); // groups whose sync list is unfolded

  constructor(
    private readonly actions: RenderPanelActions,
    private readonly getState: () => Readonly<ClientState>,
  ) {
    const clip = (): ClipBox => {
      const s = this.getState();
      return s.scene === null ? fullClip() : cloneClip(viewOf(s.scene, s.activeView).view.clip ?? fullClip());
    };
    const rotate = (axis: Axis, deg: number) => {
      const c = clip();
      const angles = quatToEuler(c.rotation);
      angles[axis] = deg;
      c.rotation = eulerToQuat(angles);
      actions.editView({ clip: c });
    };
    this.rotation = {
      x: slider({ label: "Rotate planes x (°)", name: "clip-rotate-x", min: -180, max: 180, step: 1, digits: 0, onChange: (v) => rotate("x", v) }),
      y: slider({ label: "Rotate planes y (°)", name: "clip-rotate-y", min: -90, max: 90, step: 1, digits: 0, onChange: (v) => rotate("y", v) }),
      z: slider({ label: "Rotate planes z (°)", name: "clip-rotate-z", min: -180, max: 180, step: 1, digits: 0, onChange: (v) => rotate("z", v) }),
    };
    const align = el("button", { type: "button", "data-control": "clip-align-view", title: "Turn the plane set to face the viewer" }, ["Align to view"]);
    align.addEventListener("click", () => actions.editView({ clip: alignClipToView(clip(), this.getState().camera.orientation) }));
    const resetRotation = el("button", { type: "button", "data-control": "clip-reset-rotation" }, ["Reset rotation"]);
    resetRotation.addEventListener("click", () => actions.editView({ clip: { ...clip(), rotation: { w: 1, x: 0, y: 0, z: 0 } } }));
    const resetClip = el("button", { type: "button", "data-control": "clip-reset" }, ["No clipping"]);
    resetClip.addEventListener("click", () => actions.editView({ clip: fullClip() }));

    const voxels = (axis: Axis) => this.getState().dataset?.size[axis] ?? 1;
    const showSlice = (axis: Axis, index: number) => actions.editView({ clip: oneSliceClip(clip(), axis, index, voxels(axis)) });
    this.oneSlice = checkbox("One slice", "clip-one-slice", (on) => {
      if (on) showSlice(this.sliceAxisValue, Math.floor(voxels(this.sliceAxisValue) / 2));
      else actions.editView({ clip: { ...fullClip(), rotation: clip().rotation } });
    });
    this.sliceAxis = radioGroup<Axis>("Slice axis", "clip-slice-axis", kAxes.map((a) => ({ value: a, label: a })), (axis) => {
      this.sliceAxisValue = axis;
      this.sliceIndex.set(Math.floor(voxels(axis) / 2));
      if (sliceOf(clip(), this.dims()) !== null) showSlice(axis, Math.floor(voxels(axis) / 2));
    });
    this.sliceAxis.set(this.sliceAxisValue);
    this.sliceIndex = slider({
      label: "Slice", name: "clip-slice-index", min: 0, max: 1, step: 1, digits: 0,
      onChange: (v) => showSlice(this.sliceAxisValue, v),
    });

    const selected = () => this.getState().selectedChannel;
    const channelTone = () => {
      const s = this.getState();
      return s.scene?.channels[s.selectedChannel]?.tone ?? { gamma: 1, luminance: 1, equalization: 0 };
    };
    const tone = (change: Partial<{ gamma: number; luminance: number; equalization: number }>) =>
      actions.editChannel(selected(), { tone: { ...channelTone(), ...change } });
    this.channelTone = {
      gamma: slider({ label: "2D gamma", name: "channel-tone-gamma", min: 0.1, max: 4, step: 0.01, digits: 2, onChange: (v) => tone({ gamma: v }) }),
      luminance: slider({ label: "2D luminance", name: "channel-tone-luminance", min: 0, max: 1.9, step: 0.01, digits: 2, onChange: (v) => tone({ luminance: v }) }),
      equalization: slider({ label: "Equalization", name: "channel-tone-equalization", min: 0, max: 1, step: 0.01, digits: 2, onChange: (v) => tone({ equalization: v }) }),
    };

    const view = () => {
      const s = this.getState();
      return s.scene === null ? null : viewOf(s.scene, s.activeView).view;
    };
    this.viewEqualization = slider({
      label: "View equalization", name: "view-equalization", min: 0, max: 1, step: 0.01, digits: 2,
      onChange: (v) => {
        const current = view();
        actions.editView({ toneGamma: current?.toneGamma ?? 1, toneLuminance: current?.toneLuminance ?? 1, toneEqualization: v });
      },
    });
    const overlay = (change: Partial<Overlays>) => {
      const current = view()?.overlays ?? { shading: 0, shadow: 0, shadowDirectionDeg: 135 };
      actions.editView({ overlays: { ...current, ...change } });
    };
    this.overlays = {
      shading: slider({ label: "Shading overlay (MIP)", name: "overlay-shading", min: 0, max: 1, step: 0.01, digits: 2, onChange: (v) => overlay({ shading: v }) }),
      shadow: slider({ label: "Shadow overlay", name: "overlay-shadow", min: 0, max: 1, step: 0.01, digits: 2, onChange: (v) => overlay({ shadow: v }) }),
      shadowDirectionDeg: slider({
        label: "Shadow direction (°)", name: "overlay-shadow-direction", min: 0, max: 360, step: 1, digits: 0,
        onChange: (v) => overlay({ shadowDirectionDeg: v }),
      }),
    };

    this.addGroupButton = el("button", { type: "button", "data-control": "group-add", title: "A new group holding the selected channel" }, [
      "New group with selected channel",
    ]);
    this.addGroupButton.addEventListener("click", () => {
      const next = addGroup(this.groups(), selected());
      if (next !== null) actions.setGroups(next);
    });

    // Viewers may look but not change the scene (as the workbench panel).
    this.element = el("fieldset", { class: "editable render-panel" }, [
      section("Clip planes: rotation and slice", "clip-extra", [
        ...kAxes.map((a) => this.rotation[a].element),
        el("div", { class: "button-row" }, [align, resetRotation, resetClip]),
        this.oneSlice.element,
        this.sliceAxis.element,
        this.sliceIndex.element,
      ]),
      section("2D passes", "passes", [
        el("div", { class: "muted" }, ["Selected channel (composite and layered mixes, groups)"]),
        this.channelTone.gamma.element,
        this.channelTone.luminance.element,
        this.channelTone.equalization.element,
        el("div", { class: "muted" }, ["View"]),
        this.viewEqualization.element,
        this.overlays.shading.element,
        this.overlays.shadow.element,
        this.overlays.shadowDirectionDeg.element,
      ]),
      section("Channel groups", "groups", [this.groupTree, el("div", { class: "button-row" }, [this.addGroupButton])]),
    ]);
  }

  private dims() {
    return this.getState().dataset?.size ?? { x: 1, y: 1, z: 1 };
  }

  private groups(): ChannelGroup[] {
    return this.getState().scene?.groups ?? [];
  }

  render(state: Readonly<ClientState>, changed: ReadonlySet<StateKey>): void {
    if (changed.has("role")) this.element.disabled = state.role === "viewer";
    if (!["scene", "activeView", "selectedChannel", "dataset"].some((k) => changed.has(k as StateKey))) return;
    const scene = state.scene;
    if (scene === null) return;
    const view = viewOf(scene, state.activeView).view;
    const clip = view.clip ?? fullClip();
    const angles = quatToEuler(clip.rotation);
    for (const a of kAxes) this.rotation[a].set(Math.round(angles[a]));
    const slice = sliceOf(clip, this.dims());
    this.oneSlice.set(slice !== null);
    if (slice !== null) {
      this.sliceAxisValue = slice.axis;
      this.sliceAxis.set(slice.axis);
    }
    this.setSliceRange(this.dims()[this.sliceAxisValue]);
    if (slice !== null) this.sliceIndex.set(slice.index);
    const tone = scene.channels[state.selectedChannel]?.tone ?? { gamma: 1, luminance: 1, equalization: 0 };
    this.channelTone.gamma.set(tone.gamma);
    this.channelTone.luminance.set(tone.luminance);
    this.channelTone.equalization.set(tone.equalization);
    this.viewEqualization.set(view.toneEqualization ?? 0);
    const overlays = view.overlays ?? { shading: 0, shadow: 0, shadowDirectionDeg: 135 };
    this.overlays.shading.set(overlays.shading);
    this.overlays.shadow.set(overlays.shadow);
    this.overlays.shadowDirectionDeg.set(overlays.shadowDirectionDeg);
    this.renderGroups(state);
  }

  private setSliceRange(voxels: number): void {
    const range = this.sliceIndex.element.querySelectorAll("input");
    for (const input of range) input.max = String(Math.max(0, voxels - 1));
  }

  private channelName(state: Readonly<ClientState>, index: number): string {
    return state.dataset?.channels[index]?.name || `Channel ${index + 1}`;
  }

  // The tree: each group with its channels (mix, tone, sync), then the channels in no group.
  // Rebuilt from the scene; the list is small (at most 8 groups).
  private renderGroups(state: Readonly<ClientState>): void {
    const groups = state.scene?.groups ?? [];
    const channelCount = state.scene?.channels.length ?? 0;
    const focused = document.activeElement;
    // Not rebuilt while the user types a name or a tone value there.
    if (focused instanceof HTMLInputElement && this.groupTree.contains(focused) && (focused.type === "text" || focused.type === "number")) return;
    const nodes: HTMLElement[] = groups.map((g, gi) => this.groupNode(state, g, gi, channelCount));
    const loose: number[] = [];
    for (let c = 0; c < channelCount; ++c) if (groupOf(groups, c) < 0) loose.push(c);
    nodes.push(
      el("div", { class: "group-node", "data-group": "none" }, [
        el("div", { class: "group-title muted" }, ["Not in a group (each its own)"]),
        el("ul", {}, loose.map((c) => el("li", { "data-channel": String(c) }, [this.channelName(state, c)]))),
      ]),
    );
    this.groupTree.replaceChildren(...nodes);
    this.addGroupButton.disabled = groups.length >= 8 || channelCount === 0;
  }

  private groupNode(state: Readonly<ClientState>, g: ChannelGroup, gi: number, channelCount: number): HTMLElement {
    // Handlers read the newest list (the tree may be older than the scene while the user types).
    const send = (next: ChannelGroup[]) => this.actions.setGroups(next);
    const groups = () => this.groups();
    const current = () => groups()[gi] ?? g;
    const name = el("input", { type: "text", value: g.name, "aria-label": `Name of group ${gi + 1}`, "data-control": `group-${gi}-name`, maxlength: "64" });
    name.addEventListener("change", () => send(editGroup(groups(), gi, { name: name.value })));
    const mix = el("select", { "aria-label": `Mix of ${g.name}`, "data-control": `group-${gi}-mix` }, kMixes.map((m) => el("option", { value: m.value }, [m.label])));
    mix.value = g.mix;
    mix.addEventListener("change", () => send(editGroup(groups(), gi, { mix: mix.value as ChannelMix })));
    const remove = el("button", { type: "button", "data-control": `group-${gi}-remove`, title: `Remove ${g.name} (its channels stay)` }, ["Remove"]);
    remove.addEventListener("click", () => send(removeGroup(groups(), gi)));
    const members = el(
      "ul",
      {},
      Array.from({ length: channelCount }, (_, c) => c).map((c) => {
        const box = el("input", { type: "checkbox", "aria-label": `${this.channelName(state, c)} in ${g.name}`, "data-control": `group-${gi}-channel-${c}` });
        box.checked = g.channels.includes(c);
        box.addEventListener("change", () => send(moveChannel(groups(), c, box.checked ? gi : -1)));
        return el("li", { "data-channel": String(c) }, [box, ` ${this.channelName(state, c)}`]);
      }),
    );
    const all = el("input", { type: "checkbox", "aria-label": `Sync everything in ${g.name}`, "data-control": `group-${gi}-sync-all` });
    all.checked = g.sync === kSyncAll;
    all.addEventListener("change", () => send(editGroup(groups(), gi, { sync: all.checked ? kSyncAll : 0 })));
    const syncBoxes = kSyncFields.map((f) => {
      const box = el("input", { type: "checkbox", "aria-label": `Sync ${f.label} in ${g.name}`, "data-control": `group-${gi}-sync-${f.bit}` });
      box.checked = (g.sync & f.bit) !== 0;
      box.addEventListener("change", () => send(editGroup(groups(), gi, { sync: toggleSync(current().sync, f.bit, box.checked) })));
      return el("label", { class: "sync-field" }, [box, ` ${f.label}`]);
    });
    const gamma = el("input", { type: "number", min: "0.1", max: "4", step: "0.05", value: g.tone.gamma.toFixed(2), "aria-label": `2D gamma of ${g.name}`, "data-control": `group-${gi}-tone-gamma` });
    gamma.addEventListener("change", () => {
      const v = Number(gamma.value);
      if (Number.isFinite(v) && v > 0) send(editGroup(groups(), gi, { tone: { ...current().tone, gamma: Math.min(Math.max(v, 0.1), 4) } }));
    });
    const luminance = el("input", { type: "number", min: "0", max: "1.9", step: "0.05", value: g.tone.luminance.toFixed(2), "aria-label": `2D luminance of ${g.name}`, "data-control": `group-${gi}-tone-luminance` });
    luminance.addEventListener("change", () => {
      const v = Number(luminance.value);
      if (Number.isFinite(v)) send(editGroup(groups(), gi, { tone: { ...current().tone, luminance: Math.min(Math.max(v, 0), 1.9) } }));
    });
    const details = el("details", {}, [
      el("summary", { "data-control": `group-${gi}-sync` }, ["Sync within group"]),
      el("label", { class: "sync-field" }, [all, " All"]),
      ...syncBoxes,
    ]);
    details.open = this.openSync.has(gi); // stays open across rebuilds
    details.addEventListener("toggle", () => (details.open ? this.openSync.add(gi) : this.openSync.delete(gi)));
    return el("div", { class: "group-node", "data-group": String(gi) }, [
      el("div", { class: "group-title" }, [name, mix, remove]),
      members,
      el("div", { class: "group-tone" }, [el("span", {}, ["Tone γ "]), gamma, el("span", {}, [" L "]), luminance]),
      details,
    ]);
  }
}
