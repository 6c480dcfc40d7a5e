import { describe, expect, it, vi } from "vitest";
import { defaultCamera, orbit } from "./camera";
import { defaultChannelParams, type SceneSnapshot } from "./protocol";
import { ClientStore, kLocalEditHoldMs, type WelcomeData } from "./store";

function scene(revision: number, gamma = 1): SceneSnapshot {
  return {
    revision,
    dataset: "demo",
    timepoint: 0,
    channels: [
      { ...defaultChannelParams(), gamma },
      { ...defaultChannelParams(), color: { r: 1, g: 0, b: 0 } },
    ],
    view: { mode: "dvr", sampleDistanceVoxels: 0.5, background: { r: 0, g: 0, b: 0 }, depthCue: 0 },
    camera: defaultCamera(),
  };
}

function welcome(): WelcomeData {
  return {
    sessionId: "s",
    token: "t",
    role: "owner",
    serverVersion: "0.1.0",
    renderer: "llvmpipe",
    dataset: {
      name: "demo",
      format: "demo",
      size: { x: 4, y: 4, z: 2 },
      channelCount: 2,
      timepointCount: 1,
      dtype: "u16",
      significantBits: 12,
      voxelSizeUm: { x: 1, y: 1, z: 2 },
      voxelSizeFromFile: false,
      channels: [],
    },
    scene: scene(1),
  };
}

describe("ClientStore", () => {
  it("notifies listeners with the changed keys and stops after unsubscribe", () => {
    const store = new ClientStore();
    const listener = vi.fn();
    const stop = store.subscribe(listener);
    store.setConnection("open");
    expect(listener).toHaveBeenCalledTimes(1);
    expect([...(listener.mock.calls[0]?.[1] as Set<string>)]).toEqual(["connection"]);
    stop();
    store.setConnection("closed");
    expect(listener).toHaveBeenCalledTimes(1);
  });

  it("drops the old dataset's histograms and probe reading when the session opens another dataset", () => {
    const store = new ClientStore();
    store.applyWelcome(welcome());
    store.setHistogram({ channelIndex: 1, timepoint: 0, counts: new Array(256).fill(1), dataMin: 0, dataMax: 1, voxels: 256 });
    store.setProbe({ x: 0.5, y: 0.5, hit: false, positionUm: { x: 0, y: 0, z: 0 }, voxel: { x: 0, y: 0, z: 0 }, values: [] });
    store.applyDatasetChange({ ...welcome().dataset, name: "other", channelCount: 1 }, { ...scene(2), channels: [defaultChannelParams()] });
    expect(store.state.histograms).toEqual([]);
    expect(store.state.probe).toBeNull();
  });

  it("takes session, scene and camera from Welcome", () => {
    const store = new ClientStore();
    store.applyWelcome(welcome());
    expect(store.state.sessionId).toBe("s");
    expect(store.state.scene?.channels).toHaveLength(2);
    expect(store.state.camera.distance).toBe(100);
  });

  it("edits a channel optimistically and returns the full replacement", () => {
    const store = new ClientStore();
    store.applyWelcome(welcome());
    const params = store.editChannel(1, { gamma: 2.5 }, 0);
    expect(params?.gamma).toBe(2.5);
    expect(params?.color).toEqual({ r: 1, g: 0, b: 0 });
    expect(store.state.scene?.channels[1]?.gamma).toBe(2.5);
    expect(store.editChannel(5, { gamma: 1 }, 0)).toBeNull();
  });

  it("keeps the threshold window ordered", () => {
    const store = new ClientStore();
    store.applyWelcome(welcome());
    store.editChannel(0, { highThreshold: 0.4 }, 0);
    const raised = store.editChannel(0, { lowThreshold: 0.6 }, 0);
    expect(raised?.lowThreshold).toBe(0.6);
    expect(raised?.highThreshold).toBe(0.6);
    const lowered = store.editChannel(0, { highThreshold: 0.2 }, 0);
    expect(lowered?.lowThreshold).toBe(0.2);
  });

  it("a young local edit survives a stale SceneState, an old one gives way", () => {
    const store = new ClientStore();
    store.applyWelcome(welcome());
    store.editChannel(0, { gamma: 3 }, 1000);
    store.applySceneState(scene(2, 1), 1000 + kLocalEditHoldMs / 2);
    expect(store.state.scene?.channels[0]?.gamma).toBe(3);
    expect(store.state.scene?.revision).toBe(2);
    store.applySceneState(scene(3, 1.25), 1000 + kLocalEditHoldMs * 2);
    expect(store.state.scene?.channels[0]?.gamma).toBe(1.25);
  });

  it("adopts the server camera unless the user is moving it", () => {
    const store = new ClientStore();
    store.applyWelcome(welcome());
    const moved = orbit(defaultCamera(), 0.5, 0);
    store.setCamera(moved, 0);
    const fromServer = { ...scene(2), camera: { ...defaultCamera(), distance: 42 } };
    store.applySceneState(fromServer, 10);
    expect(store.state.camera.orientation).toEqual(moved.orientation);
    store.applySceneState(fromServer, 10 + kLocalEditHoldMs);
    expect(store.state.camera.distance).toBe(42);
  });

  it("selects only existing channels", () => {
    const store = new ClientStore();
    store.applyWelcome(welcome());
    store.selectChannel(1);
    expect(store.state.selectedChannel).toBe(1);
    store.selectChannel(7);
    expect(store.state.selectedChannel).toBe(1);
  });
});
