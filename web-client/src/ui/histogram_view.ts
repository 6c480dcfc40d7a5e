// The selected channel's histogram (server-computed, 256 bins of the transfer-function input x)
// drawn under the threshold sliders, with the threshold window and its soft edges overlaid in the
// channel's colour, and a log-scale toggle. Renders from the store only.
import type { ChannelParams } from "../protocol";
import type { ClientState, StateKey } from "../store";
import { cssColor, histogramBars, thresholdWindow } from "../workbench_codec";
import { checkbox, el, type CheckControl } from "./controls";

export class HistogramView {
  readonly element: HTMLElement;
  private readonly canvas: HTMLCanvasElement;
  private readonly caption: HTMLElement;
  private readonly logScale: CheckControl;

  constructor(onLogScale: (log: boolean) => void) {
    this.canvas = el("canvas", {
      class: "histogram-canvas",
      role: "img",
      "aria-label": "Histogram of the selected channel",
      "data-info": "histogram",
      width: "256",
      height: "64",
    });
    this.caption = el("div", { class: "muted histogram-caption", "data-info": "histogram-caption" }, ["histogram: waiting for the server"]);
    this.logScale = checkbox("Log scale (h)", "histogram-log", onLogScale);
    this.element = el("div", { class: "histogram", "data-panel": "histogram" }, [this.canvas, el("div", { class: "histogram-row" }, [this.caption, this.logScale.element])]);
  }

  render(state: Readonly<ClientState>, changed: ReadonlySet<StateKey>): void {
    if (!(changed.has("histograms") || changed.has("histogramLog") || changed.has("scene") || changed.has("selectedChannel"))) return;
    this.logScale.set(state.histogramLog);
    const index = state.selectedChannel;
    const h = state.histograms[index] ?? null;
    const channel = state.scene?.channels[index];
    this.draw(h?.counts ?? null, channel, state.histogramLog);
    if (h === null) {
      this.caption.textContent = "histogram: waiting for the server";
      this.canvas.dataset["bins"] = "0";
      return;
    }
    const nonEmpty = h.counts.filter((c) => c > 0).length;
    this.canvas.dataset["bins"] = String(h.counts.length);
    this.canvas.dataset["nonEmptyBins"] = String(nonEmpty);
    this.caption.textContent = `t ${h.timepoint}: ${h.voxels.toLocaleString()} voxels, data ${formatValue(h.dataMin)}–${formatValue(h.dataMax)}`;
  }

  private draw(counts: readonly number[] | null, channel: ChannelParams | undefined, log: boolean): void {
    // Drawing-buffer pixels follow the CSS size (crisp at 4K and on HiDPI screens).
    const ratio = window.devicePixelRatio || 1;
    const cssWidth = Math.max(this.canvas.clientWidth, 64);
    const cssHeight = Math.max(this.canvas.clientHeight, 32);
    const w = Math.round(cssWidth * ratio);
    const hPx = Math.round(cssHeight * ratio);
    if (this.canvas.width !== w || this.canvas.height !== hPx) {
      this.canvas.width = w;
      this.canvas.height = hPx;
    }
    const g = this.canvas.getContext("2d");
    if (g === null) return;
    g.clearRect(0, 0, w, hPx);
    g.fillStyle = "#0e1014";
    g.fillRect(0, 0, w, hPx);
    const colour = channel?.color ?? { r: 1, g: 1, b: 1 };
    if (channel !== undefined) {
      // Threshold window: soft edges lighter, the full window stronger (x is inverted with invert).
      let win = thresholdWindow(channel.lowThreshold, channel.highThreshold, channel.softThreshold);
      if (channel.invert) win = { from: 1 - win.to, to: 1 - win.from, softFrom: 1 - win.softTo, softTo: 1 - win.softFrom };
      g.fillStyle = cssColor(colour, 0.12);
      g.fillRect(win.softFrom * w, 0, (win.softTo - win.softFrom) * w, hPx);
      g.fillStyle = cssColor(colour, 0.22);
      g.fillRect(win.from * w, 0, (win.to - win.from) * w, hPx);
      g.fillStyle = cssColor(colour, 0.9);
      g.fillRect(win.from * w - ratio / 2, 0, ratio, hPx);
      g.fillRect(win.to * w - ratio / 2, 0, ratio, hPx);
    }
    if (counts === null) return;
    const bars = histogramBars(counts, log);
    const barWidth = w / bars.length;
    g.fillStyle = "#cfd6de";
    bars.forEach((b, i) => {
      if (b <= 0) return;
      const height = Math.max(ratio, b * (hPx - 2 * ratio));
      g.fillRect(i * barWidth, hPx - height, Math.max(barWidth - 0.25, 0.75), height);
    });
  }
}

function formatValue(v: number): string {
  return Number.isInteger(v) ? String(v) : v.toPrecision(4);
}
