// SPEC §3 several views tiled into the one streamed frame: the browser twin of view_tile and
// view_at_pixel in server/core/scene.cpp. Tiles here are in CSS order (y from the top), which is
// how pointer input reaches us; the server splits the frame the same way (left half = width / 2
// rounded down, upper half = height / 2 rounded down).
import type { CameraState } from "./camera";
import type { SceneSnapshot, ViewParams } from "./protocol";
export type ViewLayout = "single" | "side-by-side" | "quad";

export const kViewLayouts: readonly ViewLayout[] = ["single", "side-by-side", "quad"];

export interface Tile {
  x: number;
  y: number; // from the top
  width: number;
  height: number;
}

export function viewCount(layout: ViewLayout): number {
  return layout === "single" ? 1 : layout === "side-by-side" ? 2 : 4;
}

export function viewTile(layout: ViewLayout, index: number, width: number, height: number): Tile {
  const left = layout === "single" ? width : Math.floor(width / 2);
  const top = layout === "quad" ? Math.floor(height / 2) : height;
  const column = layout === "single" ? 0 : index % 2;
  const row = layout === "quad" ? Math.floor(index / 2) : 0;
  return {
    x: column === 0 ? 0 : left,
    y: row === 0 ? 0 : top,
    width: column === 0 ? left : width - left,
    height: row === 0 ? top : height - top,
  };
}

// The view under (x, y from the top) of a width x height frame; points outside clamp to the
// nearest tile.
export function viewAtPixel(layout: ViewLayout, width: number, height: number, x: number, y: number): number {
  const column = layout !== "single" && x >= Math.floor(width / 2) ? 1 : 0;
  const row = layout === "quad" && y >= Math.floor(height / 2) ? 1 : 0;
  return row * 2 + column;
}

// The scene's layout (servers without multi-view send none: one view).
export function sceneLayout(scene: SceneSnapshot | null | undefined): ViewLayout {
  return scene?.layout ?? "single";
}

// View `index` of the scene (0 = scene.view / scene.camera), or view 0 when there is no such view.
export function viewOf(scene: SceneSnapshot, index: number): { view: ViewParams; camera: CameraState } {
  const extra = index > 0 ? scene.extraViews?.[index - 1] : undefined;
  return extra ?? { view: scene.view, camera: scene.camera };
}

// A copy of the scene with view `index`'s parameters and/or camera replaced.
export function withView(
  scene: SceneSnapshot,
  index: number,
  change: { view?: ViewParams; camera?: CameraState },
): SceneSnapshot {
  if (index <= 0 || scene.extraViews?.[index - 1] === undefined) {
    return { ...scene, view: change.view ?? scene.view, camera: change.camera ?? scene.camera };
  }
  const extraViews = scene.extraViews.slice();
  const old = extraViews[index - 1]!;
  extraViews[index - 1] = { view: change.view ?? old.view, camera: change.camera ?? old.camera };
  return { ...scene, extraViews };
}

// What the value probe asks for at (x, y from the top) of a width x height frame: the view under
// the pointer and the point's position within that view's tile, normalized to [0, 1] (the server
// casts the ray through that view's camera at the tile's aspect).
export function probeTarget(
  layout: ViewLayout,
  width: number,
  height: number,
  x: number,
  y: number,
): { viewId: number; x: number; y: number } {
  const viewId = viewAtPixel(layout, width, height, x, y);
  const tile = viewTile(layout, viewId, width, height);
  const normalized = (v: number, start: number, size: number) => (size > 0 ? Math.min(Math.max((v - start) / size, 0), 1) : 0.5);
  return { viewId, x: normalized(x, tile.x, tile.width), y: normalized(y, tile.y, tile.height) };
}

// The layout this client is shown: one view while it looks around independently (the server
// then draws only view 0 for it), else the scene's.
export function shownLayout(scene: SceneSnapshot | null | undefined, independent: boolean): ViewLayout {
  return independent ? "single" : sceneLayout(scene);
}
