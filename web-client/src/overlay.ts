// The quality indicator, the scale bar, the connection line, the error toast and the help card.
import { viewHeightAtTarget } from "./camera";
import { kShortcuts } from "./keyboard";
import { chooseScaleBar } from "./scale_bar";
import type { ClientState, QualityState, StateKey } from "./store";
import { el } from "./ui/controls";

const kToastMs = 5000;

export class Overlay {
  private toastTimer: ReturnType<typeof setTimeout> | null = null;

  constructor(
    private readonly quality: HTMLElement,
    private readonly scaleBar: HTMLElement,
    private readonly connection: HTMLElement,
    private readonly toast: HTMLElement,
    private readonly canvas: HTMLCanvasElement,
    private readonly onToastExpired: () => void,
  ) {}

  render(state: Readonly<ClientState>, changed: ReadonlySet<StateKey>): void {
    if (changed.has("quality")) this.renderQuality(state);
    if (changed.has("camera") || changed.has("dataset")) this.renderScaleBar(state);
    if (changed.has("connection")) this.renderConnection(state);
    if (changed.has("error")) this.renderError(state);
  }

  // The canvas's CSS size changed (the scale depends on it).
  onResize(state: Readonly<ClientState>): void {
    this.renderScaleBar(state);
  }

  private renderQuality(state: Readonly<ClientState>): void {
    const q = state.quality;
    const latency = q.latencyMs === null ? "—" : `${Math.round(q.latencyMs)} ms`;
    const rtt = q.roundTripMs === null ? "—" : `${Math.round(q.roundTripMs)} ms`;
    this.quality.textContent =
      `${q.fps.toFixed(1)} fps  latency ${latency}  rtt ${rtt}\n` +
      `${q.kilobytesPerFrame.toFixed(1)} kB/frame  ${Math.round(q.kilobitsPerSecond)} kbit/s\n` +
      `${tierLine(q)}\n` +
      `render ${q.renderMs.toFixed(1)} ms  encode ${q.encodeMs.toFixed(1)} ms`;
    this.quality.dataset["tier"] = q.tier;
  }

  private renderScaleBar(state: Readonly<ClientState>): void {
    const cssHeight = this.canvas.clientHeight;
    const bar = state.dataset === null || cssHeight <= 0 ? null : chooseScaleBar(viewHeightAtTarget(state.camera) / cssHeight);
    this.scaleBar.hidden = bar === null;
    if (bar === null) return;
    const line = this.scaleBar.querySelector<HTMLElement>(".scale-bar-line");
    const label = this.scaleBar.querySelector<HTMLElement>(".scale-bar-label");
    if (line !== null) line.style.width = `${bar.widthPx.toFixed(1)}px`;
    if (label !== null) label.textContent = state.camera.projection === "perspective" ? `${bar.label} (at focus)` : bar.label;
  }

  private renderConnection(state: Readonly<ClientState>): void {
    const text = { connecting: "connecting…", open: "", closed: "disconnected — reconnecting…" }[state.connection];
    this.connection.textContent = text;
    this.connection.dataset["state"] = state.connection;
  }

  private renderError(state: Readonly<ClientState>): void {
    if (this.toastTimer !== null) clearTimeout(this.toastTimer);
    this.toastTimer = null;
    const error = state.error;
    this.toast.hidden = error === null;
    if (error === null) return;
    this.toast.textContent = error.code ? `${error.message} (${error.code})` : error.message;
    this.toast.classList.toggle("info", error.level === "info");
    this.toastTimer = setTimeout(() => this.onToastExpired(), kToastMs);
  }
}

export class HelpCard {
  private restoreFocus: HTMLElement | null = null;

  constructor(private readonly root: HTMLElement) {
    const rows = kShortcuts.map((s) =>
      el("tr", {}, [el("td", {}, s.keys.flatMap((k, i) => [i > 0 ? " " : "", el("kbd", {}, [k === " " ? "Space" : k])])), el("td", {}, [s.description])]),
    );
    const mouse: [string, string][] = [
      ["Drag", "Orbit"],
      ["Right / middle / Shift + drag", "Pan"],
      ["Wheel", "Zoom"],
      ["Two fingers", "Pinch to zoom, move to pan"],
    ];
    const close = el("button", { type: "button", "data-control": "help-close" }, ["Close"]);
    close.addEventListener("click", () => this.hide());
    root.append(
      el("div", { class: "help-card" }, [
        el("h2", { id: "help-title" }, ["Keyboard and mouse"]),
        el("table", {}, [el("tbody", {}, [...rows, ...mouse.map(([k, v]) => el("tr", {}, [el("td", {}, [k]), el("td", {}, [v])]))])]),
        close,
      ]),
    );
    root.addEventListener("click", (e) => {
      if (e.target === root) this.hide();
    });
    root.addEventListener("keydown", (e) => {
      if (e.key === "Escape" || e.key === "?") {
        e.preventDefault();
        e.stopPropagation();
        this.hide();
      }
    });
  }

  get visible(): boolean {
    return !this.root.hidden;
  }

  toggle(): void {
    if (this.visible) this.hide();
    else this.show();
  }

  show(): void {
    this.restoreFocus = document.activeElement instanceof HTMLElement ? document.activeElement : null;
    this.root.hidden = false;
    this.root.querySelector<HTMLElement>("button")?.focus();
  }

  hide(): void {
    this.root.hidden = true;
    this.restoreFocus?.focus();
  }
}

// The tier line of the stats overlay: the frame's tier and size, and for large volumes the
// pyramid level an interactive frame was drawn from (level n = 1/2^n of the voxels per axis).
export function tierLine(q: Pick<QualityState, "tier" | "width" | "height" | "resolutionLevel">): string {
  const level = q.resolutionLevel ?? 0;
  const pyramid = level > 0 ? `  level ${level} (1/${2 ** level})` : "";
  return `${q.tier}  ${q.width}×${q.height}${pyramid}`;
}
