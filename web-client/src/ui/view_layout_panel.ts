// SPEC §3 several views per session: the layout selector (one view, two side by side, 2 × 2),
// camera sync, and outlines over the stage showing each view's tile and which one input goes to.
import type { ClientState, StateKey } from "../store";
import { kViewLayouts, sceneLayout, viewCount, viewTile, type ViewLayout } from "../views";
import { checkbox, el, radioGroup, section, type CheckControl } from "./controls";

export interface ViewLayoutActions {
  setLayout(change: { layout?: ViewLayout; cameraSync?: boolean }): void;
}

const kLayoutLabels: Record<ViewLayout, string> = { single: "One", "side-by-side": "Side by side", quad: "2 × 2" };

export class ViewLayoutPanel {
  readonly element: HTMLFieldSetElement;
  private readonly layout;
  private readonly sync: CheckControl;
  private readonly activeInfo = el("div", { class: "muted", "data-info": "active-view" });
  private readonly tiles = el("div", { class: "view-tiles", "aria-hidden": "true" });

  // `stage` holds the canvas; the outlines are laid over it.
  constructor(
    stage: HTMLElement,
    private readonly canvas: HTMLCanvasElement,
    actions: ViewLayoutActions,
  ) {
    this.layout = radioGroup<ViewLayout>(
      "View layout",
      "view-layout",
      kViewLayouts.map((value) => ({ value, label: kLayoutLabels[value] })),
      (layout) => actions.setLayout({ layout }),
    );
    this.sync = checkbox("Sync cameras", "camera-sync", (cameraSync) => actions.setLayout({ cameraSync }));
    this.element = el("fieldset", { class: "editable" }, [
      section("Views", "views", [this.layout.element, this.sync.element, this.activeInfo]),
    ]);
    stage.append(this.tiles);
  }

  render(state: Readonly<ClientState>, changed: ReadonlySet<StateKey>, independent: boolean): void {
    if (changed.has("role")) this.element.disabled = state.role === "viewer";
    if (!changed.has("scene") && !changed.has("activeView") && !changed.has("presence")) return;
    const layout = sceneLayout(state.scene);
    this.layout.set(layout);
    this.sync.set(state.scene?.cameraSync ?? false);
    const count = viewCount(layout);
    this.activeInfo.textContent = independent
      ? "Looking around independently: one view"
      : count > 1
        ? `Input goes to view ${state.activeView + 1} of ${count} (press in a view to choose it)`
        : "";
    this.layoutTiles(independent ? "single" : layout, state.activeView);
  }

  // Outlines in CSS pixels of the canvas, split the way the server splits the frame.
  layoutTiles(layout: ViewLayout, active: number): void {
    const count = viewCount(layout);
    if (count === 1) {
      this.tiles.replaceChildren();
      this.tiles.dataset["layout"] = layout;
      return;
    }
    const width = this.canvas.clientWidth;
    const height = this.canvas.clientHeight;
    const nodes: HTMLElement[] = [];
    for (let v = 0; v < count; ++v) {
      const t = viewTile(layout, v, width, height);
      const node = el("div", { class: "view-tile", "data-view": String(v) });
      node.style.left = `${t.x}px`;
      node.style.top = `${t.y}px`;
      node.style.width = `${t.width}px`;
      node.style.height = `${t.height}px`;
      node.classList.toggle("active", v === active);
      nodes.push(node);
    }
    this.tiles.dataset["layout"] = layout;
    this.tiles.replaceChildren(...nodes);
  }
}
