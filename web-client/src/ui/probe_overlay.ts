// The value probe's overlay: a small box near the cursor with the position, voxel and each
// channel's value under it (what the server read from the volume along the ray).
import type { ClientState, StateKey } from "../store";
import { formatProbe } from "../workbench_codec";
import { el } from "./controls";

export class ProbeOverlay {
  readonly element = el("div", { class: "probe", role: "status", "aria-label": "Values under the cursor", "data-info": "probe", hidden: "" });

  constructor(private readonly canvas: HTMLCanvasElement) {}

  render(state: Readonly<ClientState>, changed: ReadonlySet<StateKey>): void {
    if (!changed.has("probe") && !changed.has("probeEnabled")) return;
    const r = state.probe;
    if (!state.probeEnabled || r === null) {
      this.element.hidden = true;
      return;
    }
    const names = state.dataset?.channels.map((c) => c.name) ?? [];
    const lines = formatProbe(r, names, state.dataset?.dtype ?? "");
    this.element.replaceChildren(...lines.map((l) => el("div", {}, [l])));
    this.element.dataset["hit"] = String(r.hit);
    this.element.hidden = false;
    // Beside the cursor, flipped to stay inside the view.
    const w = this.canvas.clientWidth;
    const h = this.canvas.clientHeight;
    const px = r.x * w;
    const py = r.y * h;
    this.element.style.left = `${px < w - 380 ? px + 16 : Math.max(0, px - 376)}px`;
    this.element.style.top = `${py < h - 120 ? py + 16 : Math.max(0, py - 112)}px`;
  }
}
