import { describe, expect, it } from "vitest";
import { defaultCamera } from "./camera";
import { decodeServerMessage, defaultChannelParams, encodeClientMessage, pb, sceneFromProto, viewLayoutMessage, type SceneSnapshot, type ViewParams } from "./protocol";
import { ClientStore, kLocalEditHoldMs } from "./store";
import { kViewLayouts, probeTarget, shownLayout, viewAtPixel, viewCount, viewOf, viewTile } from "./views";

const kView: ViewParams = { mode: "dvr", sampleDistanceVoxels: 0.5, background: { r: 0, g: 0, b: 0 }, depthCue: 0 };

// A quad scene as the server sends it: extra views' cameras carry their view id.
function quadScene(revision: number, distances = [100, 200, 300, 400]): SceneSnapshot {
  return {
    revision,
    dataset: "demo",
    timepoint: 0,
    channels: [defaultChannelParams()],
    view: { ...kView },
    camera: { ...defaultCamera(), distance: distances[0]! },
    layout: "quad",
    cameraSync: false,
    extraViews: [1, 2, 3].map((id) => ({
      view: { ...kView, mode: id === 1 ? "mip" : "dvr" },
      camera: { ...defaultCamera(), viewId: id, distance: distances[id]! },
    })),
  };
}

function quadStore(): ClientStore {
  const store = new ClientStore();
  store.applyWelcome({
    sessionId: "s",
    token: "t",
    role: "owner",
    serverVersion: "",
    renderer: "",
    dataset: {
      name: "demo", format: "demo", size: { x: 4, y: 4, z: 2 }, channelCount: 1, timepointCount: 1, dtype: "u16",
      significantBits: 12, voxelSizeUm: { x: 1, y: 1, z: 1 }, voxelSizeFromFile: false, channels: [],
    },
    scene: quadScene(1),
  });
  return store;
}

describe("view layouts (SPEC §3 views)", () => {
  it("tiles cover the frame without overlap and the pointer finds its tile", () => {
    for (const layout of kViewLayouts) {
      const w = 51;
      const h = 33;
      const owner = new Array<number>(w * h).fill(-1);
      let overlaps = 0;
      for (let v = 0; v < viewCount(layout); ++v) {
        const t = viewTile(layout, v, w, h);
        for (let y = t.y; y < t.y + t.height; ++y) {
          for (let x = t.x; x < t.x + t.width; ++x) {
            if (owner[y * w + x] !== -1) ++overlaps;
            owner[y * w + x] = v;
          }
        }
      }
      expect(overlaps).toBe(0);
      expect(owner.includes(-1)).toBe(false);
      let misrouted = 0;
      for (let y = 0; y < h; ++y) {
        for (let x = 0; x < w; ++x) if (viewAtPixel(layout, w, h, x, y) !== owner[y * w + x]) ++misrouted;
      }
      expect(misrouted).toBe(0);
    }
    // As the server splits it (core::view_tile): the left column and upper row are the rounded-down halves.
    expect(viewTile("quad", 3, 51, 33)).toEqual({ x: 25, y: 16, width: 26, height: 17 });
    expect(viewTile("side-by-side", 1, 51, 33)).toEqual({ x: 25, y: 0, width: 26, height: 33 });
  });

  it("reads the layout and extra views from a Scene and writes SetViewLayout", () => {
    const scene = sceneFromProto({
      layout: pb.ViewLayout.VIEW_LAYOUT_SIDE_BY_SIDE,
      cameraSync: true,
      view: { viewId: 0, camera: { viewId: 0, distance: 5 } },
      extraViews: [{ viewId: 1, mode: pb.RenderMode.RENDER_MODE_MIP, camera: { viewId: 1, distance: 7 } }],
    });
    expect(scene.layout).toBe("side-by-side");
    expect(scene.cameraSync).toBe(true);
    expect(viewOf(scene, 1).view.mode).toBe("mip");
    expect(viewOf(scene, 1).camera).toMatchObject({ viewId: 1, distance: 7 });
    expect(sceneFromProto({}).layout).toBe("single");
    const bytes = encodeClientMessage({ seq: 3, ...viewLayoutMessage({ layout: "quad" }) });
    const back = pb.ClientMessage.decode(bytes);
    expect(back.setViewLayout?.layout).toBe(pb.ViewLayout.VIEW_LAYOUT_QUAD);
    expect(back.setViewLayout?.hasOwnProperty("cameraSync")).toBe(false); // absent: the server keeps sync
    const sync = pb.ClientMessage.decode(encodeClientMessage({ seq: 4, ...viewLayoutMessage({ cameraSync: false }) }));
    expect(sync.setViewLayout?.hasOwnProperty("cameraSync")).toBe(true);
    expect(sync.setViewLayout?.layout ?? 0).toBe(pb.ViewLayout.VIEW_LAYOUT_UNSPECIFIED);
    expect(decodeServerMessage(new Uint8Array([0xff])).ok).toBe(false);
  });

  it("routes camera and view edits to the active view", () => {
    const store = quadStore();
    expect(store.state.activeView).toBe(0);
    expect(store.state.camera.distance).toBe(100);
    store.setActiveView(2);
    expect(store.state.activeView).toBe(2);
    expect(store.state.camera).toMatchObject({ viewId: 2, distance: 300 });
    const edited = store.editView({ depthCue: 0.5 }, 0);
    expect(edited?.depthCue).toBe(0.5);
    expect(viewOf(store.state.scene!, 2).view.depthCue).toBe(0.5);
    expect(store.state.scene!.view.depthCue).toBe(0); // view 0 untouched
    // A SceneState keeps the young local edit of view 2 and moves the local camera to the server's view 2 camera later.
    store.applySceneState(quadScene(2, [100, 200, 333, 400]), kLocalEditHoldMs / 2);
    expect(viewOf(store.state.scene!, 2).view.depthCue).toBe(0.5);
    expect(store.state.camera.distance).toBe(333);
    store.setActiveView(1);
    expect(store.activeViewParams?.mode).toBe("mip");
    store.setActiveView(9); // no such view
    expect(store.state.activeView).toBe(1);
  });

  it("falls back to view 0 when the layout shrinks", () => {
    const store = quadStore();
    store.setActiveView(3);
    const single: SceneSnapshot = { ...quadScene(3), layout: "single", extraViews: [] };
    store.applySceneState(single, 10_000);
    expect(store.state.activeView).toBe(0);
    expect(store.state.camera.viewId).toBe(0);
    store.setActiveView(1);
    expect(store.state.activeView).toBe(0);
  });
});

describe("value probe in multi-view layouts", () => {
  it("asks the view under the pointer, in that tile's normalized coordinates", () => {
    expect(probeTarget("single", 200, 100, 50, 25)).toEqual({ viewId: 0, x: 0.25, y: 0.25 });
    // Side by side, 201 wide: view 0 is columns 0..99, view 1 columns 100..200 (101 wide).
    expect(probeTarget("side-by-side", 201, 100, 50, 50)).toEqual({ viewId: 0, x: 0.5, y: 0.5 });
    const right = probeTarget("side-by-side", 201, 100, 100 + 50.5, 25);
    expect(right.viewId).toBe(1);
    expect(right.x).toBeCloseTo(0.5, 10);
    expect(right.y).toBeCloseTo(0.25, 10);
    // Quad: view 3 is the lower right tile.
    const q = probeTarget("quad", 200, 100, 150, 75);
    expect(q).toEqual({ viewId: 3, x: 0.5, y: 0.5 });
    expect(probeTarget("quad", 200, 100, 20, 80).viewId).toBe(2);
    expect(probeTarget("quad", 200, 100, 180, 10).viewId).toBe(1);
  });

  it("agrees with viewTile and viewAtPixel everywhere and stays in [0, 1]", () => {
    const wrong: string[] = [];
    for (const layout of kViewLayouts) {
      for (const [w, h] of [[640, 480], [641, 481], [3, 3]] as const) {
        for (let x = -2; x <= w + 2; x += Math.max(1, Math.floor(w / 17))) {
          for (let y = -2; y <= h + 2; y += Math.max(1, Math.floor(h / 13))) {
            const t = probeTarget(layout, w, h, x, y);
            const tile = viewTile(layout, t.viewId, w, h);
            const inside = x >= tile.x && x <= tile.x + tile.width && y >= tile.y && y <= tile.y + tile.height;
            const ok =
              t.viewId === viewAtPixel(layout, w, h, x, y) &&
              t.x >= 0 && t.x <= 1 && t.y >= 0 && t.y <= 1 &&
              (!inside || (Math.abs(tile.x + t.x * tile.width - x) < 1e-9 && Math.abs(tile.y + t.y * tile.height - y) < 1e-9));
            if (!ok) wrong.push(`${layout} ${w}x${h} at ${x},${y}: ${JSON.stringify(t)}`);
          }
        }
      }
    }
    expect(wrong).toEqual([]);
  });

  it("routes by one view while the client looks around independently", () => {
    expect(shownLayout(quadScene(1), false)).toBe("quad");
    expect(shownLayout(quadScene(1), true)).toBe("single");
    expect(shownLayout(null, false)).toBe("single");
  });
});
