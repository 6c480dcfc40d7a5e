// The value probe's overlay: a small box near the cursor with the position, voxel and each
// channel's value under it (what the server read from the volume along the ray).
import type { ClientState, StateKey } from "../store";
import { viewTile, type ViewLayout } from "../views";
import { formatProbe } from "../workbench_codec";
import { el } from "./controls";

export class ProbeOverlay {
  readonly element = el("div", { class: "probe", role: "status", "aria-label": "Values under the cursor", "data-info": "probe", hidden: "" });

  // `layout`: the layout this client is shown (the reading's x, y lie in its view's tile).
  constructor(
    private readonly canvas: HTMLCanvasElement,
    private readonly layout: () => ViewLayout = () => "single",
  ) {}

  render(state: Readonly<ClientState>, changed: ReadonlySet<StateKey>): void {
    if (!changed.has("probe") && !changed.has("probeEnabled")) return;
    const r = state.probe;
    if (!state.probeEnabled || r === null) {
      this.element.hidden = true;
      return;
    }
    const names = state.dataset?.channels.map((c) => c.name) ?? [];
    const layout = this.layout();
    const viewId = r.viewId ?? 0;
    const lines = formatProbe(r, names, state.dataset?.dtype ?? "");
    if (layout !== "single") lines.unshift(`view ${viewId + 1}`);
    this.element.replaceChildren(...lines.map((l) => el("div", {}, [l])));
    this.element.dataset["hit"] = String(r.hit);
    this.element.dataset["view"] = String(viewId);
    this.element.hidden = false;
    // Beside the cursor, flipped to stay inside the view.
    const w = this.canvas.clientWidth;
    const h = this.canvas.clientHeight;
    const tile = viewTile(layout, viewId, w, h);
    const px = tile.x + r.x * tile.width;
    const py = tile.y + r.y * tile.height;
    this.element.style.left = `${px < w - 380 ? px + 16 : Math.max(0, px - 376)}px`;
    this.element.style.top = `${py < h - 120 ? py + 16 : Math.max(0, py - 112)}px`;
  }
}
