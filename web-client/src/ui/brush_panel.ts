// The paint-selection section of the side panel (SPEC §6): brush palette, radius / threshold /
// falloff / iterations controls, selection commands, the selection's statistics and the channel
// calculation dialog. Also the canvas overlay that previews the brush circles of a stroke at once,
// before the server's tinted frame arrives.
import { radioGroup, section, slider, el, type SliderControl } from "./controls";
import {
  defaultBrushSettings,
  describeSelection,
  previewCircles,
  withRadii,
  type BrushSettings,
  type BrushTool,
  type PreviewCircle,
  type SelectionSummary,
  type StrokePoint,
} from "./brush";

export type SelectionAction = "undo" | "redo" | "clear" | "extract" | "delete" | "export";
export type ChannelOpName = "add" | "subtract" | "divide" | "min" | "invert";

export interface BrushPanelActions {
  setPainting(painting: boolean): void;
  selectionCommand(action: SelectionAction): void;
  channelCalculation(op: ChannelOpName, a: number, b: number): void;
}

export class BrushPanel {
  readonly element: HTMLElement;
  private settings: BrushSettings = defaultBrushSettings();
  private paintingOn = false;
  private readonly paintToggle: HTMLButtonElement;
  private readonly tools;
  private readonly inner: SliderControl;
  private readonly outer: SliderControl;
  private readonly threshold: SliderControl;
  private readonly falloff: SliderControl;
  private readonly iterations: SliderControl;
  private readonly status = el("div", { class: "muted", "data-info": "selection" }, ["nothing selected"]);
  private readonly opSelect = el("select", { "data-control": "calc-op", "aria-label": "Operation" });
  private readonly aSelect = el("select", { "data-control": "calc-a", "aria-label": "Channel A" });
  private readonly bSelect = el("select", { "data-control": "calc-b", "aria-label": "Channel B" });
  private channelNames: string[] = [];

  constructor(private readonly actions: BrushPanelActions) {
    this.paintToggle = el("button", { type: "button", "data-action": "paint", "aria-pressed": "false" }, ["Paint selection"]);
    this.paintToggle.addEventListener("click", () => this.setPainting(!this.paintingOn));
    this.tools = radioGroup<BrushTool>(
      "Brush",
      "brush",
      [
        { value: "select", label: "Select (B)" },
        { value: "append", label: "Append (A)" },
        { value: "erase", label: "Erase (E)" },
        { value: "diffuse", label: "Diffuse (D)" },
      ],
      (tool) => this.setTool(tool),
    );
    const r = (name: string, label: string, onChange: (v: number) => void) =>
      slider({ label, name, min: 1, max: 200, step: 1, digits: 0, onChange });
    this.inner = r("brush-r1", "Inner radius r1 (px)", (v) => this.update(withRadii(this.settings, v, this.settings.outerRadiusPx)));
    this.outer = r("brush-r2", "Outer radius r2 (px)", (v) => this.update(withRadii(this.settings, Math.min(this.settings.innerRadiusPx, v), v)));
    this.threshold = slider({ label: "Seed threshold", name: "brush-threshold", min: 0, max: 1, step: 0.01, digits: 2, onChange: (v) => this.update({ ...this.settings, threshold: v }) });
    this.falloff = slider({ label: "Value falloff", name: "brush-falloff", min: 0, max: 0.1, step: 0.001, digits: 3, onChange: (v) => this.update({ ...this.settings, valueFalloff: v }) });
    this.iterations = slider({ label: "Iterations", name: "brush-iterations", min: 1, max: 200, step: 1, digits: 0, onChange: (v) => this.update({ ...this.settings, iterations: Math.round(v) }) });
    const button = (action: SelectionAction, label: string) => {
      const b = el("button", { type: "button", "data-action": `selection-${action}` }, [label]);
      b.addEventListener("click", () => this.actions.selectionCommand(action));
      return b;
    };
    for (const [value, label] of [["add", "A + B"], ["subtract", "A − B"], ["divide", "A / B"], ["min", "min(A, B)"], ["invert", "invert A"]]) {
      this.opSelect.append(el("option", { value: value! }, [label!]));
    }
    const calc = el("button", { type: "button", "data-action": "channel-calc" }, ["New channel"]);
    calc.addEventListener("click", () =>
      this.actions.channelCalculation(this.opSelect.value as ChannelOpName, Number(this.aSelect.value), Number(this.bSelect.value)),
    );
    const dialog = el("details", { "data-panel": "channel-calc" }, [
      el("summary", {}, ["Channel calculation"]),
      el("div", { class: "calc-row" }, [this.aSelect, this.opSelect, this.bSelect, calc]),
    ]);
    this.element = section("Paint selection", "segment", [
      this.paintToggle,
      this.tools.element,
      this.inner.element,
      this.outer.element,
      this.threshold.element,
      this.falloff.element,
      this.iterations.element,
      el("div", { class: "button-row" }, [button("undo", "Undo"), button("redo", "Redo"), button("clear", "Clear")]),
      el("div", { class: "button-row" }, [button("extract", "Extract"), button("delete", "Delete"), button("export", "Export TIFF")]),
      this.status,
      dialog,
    ]);
    this.update(this.settings);
  }

  get brush(): BrushSettings {
    return this.settings;
  }

  get painting(): boolean {
    return this.paintingOn;
  }

  setPainting(on: boolean): void {
    this.paintingOn = on;
    this.paintToggle.setAttribute("aria-pressed", String(on));
    this.paintToggle.textContent = on ? "Painting — Esc to orbit" : "Paint selection";
    this.actions.setPainting(on);
  }

  setTool(tool: BrushTool): void {
    this.update({ ...this.settings, tool });
    if (!this.paintingOn) this.setPainting(true);
  }

  showSelection(summary: SelectionSummary | undefined): void {
    this.status.textContent = describeSelection(summary);
    this.status.dataset["voxels"] = String(summary?.voxels ?? 0);
  }

  setChannels(names: string[]): void {
    if (names.length === this.channelNames.length && names.every((n, i) => n === this.channelNames[i])) return;
    this.channelNames = names;
    for (const select of [this.aSelect, this.bSelect]) {
      const keep = select.value;
      select.replaceChildren(...names.map((n, i) => el("option", { value: String(i) }, [`${i}: ${n}`])));
      if (keep !== "" && Number(keep) < names.length) select.value = keep;
    }
    if (names.length > 1 && this.bSelect.value === this.aSelect.value) this.bSelect.value = "1";
  }

  private update(s: BrushSettings): void {
    this.settings = s;
    this.tools.set(s.tool);
    this.inner.set(s.innerRadiusPx);
    this.outer.set(s.outerRadiusPx);
    this.threshold.set(s.threshold);
    this.falloff.set(s.valueFalloff);
    this.iterations.set(s.iterations);
  }
}

// Draws the stroke's brush circles (inner solid, outer dashed) on a 2D canvas laid over the view;
// `scale` converts drawing-buffer pixels to the overlay's CSS pixels.
export class BrushPreview {
  private circles: PreviewCircle[] = [];
  private hideTimer: ReturnType<typeof setTimeout> | null = null;

  constructor(private readonly canvas: HTMLCanvasElement) {}

  show(points: readonly StrokePoint[], view: { width: number; height: number }, settings: BrushSettings): void {
    if (this.hideTimer !== null) clearTimeout(this.hideTimer);
    this.hideTimer = null;
    this.circles = previewCircles(points, view, settings);
    this.draw(view);
  }

  // Keeps the preview until the server's frame shows the result, at most `ms`.
  hideAfter(ms: number): void {
    if (this.hideTimer !== null) clearTimeout(this.hideTimer);
    this.hideTimer = setTimeout(() => this.clear(), ms);
  }

  clear(): void {
    this.circles = [];
    const ctx = this.canvas.getContext("2d");
    ctx?.clearRect(0, 0, this.canvas.width, this.canvas.height);
    this.canvas.dataset["circles"] = "0";
  }

  private draw(view: { width: number; height: number }): void {
    const rect = this.canvas.getBoundingClientRect();
    const w = Math.max(1, Math.round(rect.width));
    const h = Math.max(1, Math.round(rect.height));
    if (this.canvas.width !== w || this.canvas.height !== h) {
      this.canvas.width = w;
      this.canvas.height = h;
    }
    const ctx = this.canvas.getContext("2d");
    this.canvas.dataset["circles"] = String(this.circles.length);
    if (ctx === null) return;
    ctx.clearRect(0, 0, w, h);
    const sx = w / Math.max(view.width, 1);
    const sy = h / Math.max(view.height, 1);
    ctx.lineWidth = 1;
    ctx.strokeStyle = "rgba(255, 255, 0, 0.8)";
    ctx.setLineDash([4, 3]);
    for (const c of this.circles) {
      ctx.beginPath();
      ctx.ellipse(c.x * sx, c.y * sy, c.outer * sx, c.outer * sy, 0, 0, 2 * Math.PI);
      ctx.stroke();
    }
    ctx.setLineDash([]);
    ctx.fillStyle = "rgba(255, 255, 0, 0.25)";
    for (const c of this.circles) {
      ctx.beginPath();
      ctx.ellipse(c.x * sx, c.y * sy, c.inner * sx, c.inner * sy, 0, 0, 2 * Math.PI);
      ctx.fill();
    }
  }
}
