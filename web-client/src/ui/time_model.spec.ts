import { describe, expect, it } from "vitest";
import { defaultCamera } from "../camera";
import { datasetListFromProto, defaultChannelParams, pb, playbackFromProto, sceneFromProto, type DatasetInfo, type SceneSnapshot } from "../protocol";
import { ClientStore, kLocalEditHoldMs } from "../store";
import { browserRows, describeDataset, parseFps, timeView } from "./time_model";

function info(timepoints: number, name = "series"): DatasetInfo {
  return {
    name,
    format: "tiff",
    size: { x: 24, y: 16, z: 8 },
    channelCount: 2,
    timepointCount: timepoints,
    dtype: "u16",
    significantBits: 12,
    voxelSizeUm: { x: 0.5, y: 0.5, z: 2 },
    voxelSizeFromFile: true,
    channels: [],
  };
}

function scene(timepoint: number, playing = false, dataset = "series"): SceneSnapshot {
  return {
    revision: 1,
    dataset,
    timepoint,
    channels: [defaultChannelParams()],
    view: { mode: "dvr", sampleDistanceVoxels: 0.5, background: { r: 0, g: 0, b: 0 }, depthCue: 0 },
    camera: defaultCamera(),
    playback: { playing, fps: 8, loop: true },
  };
}

function store(timepoints: number, role = "owner", playing = false): ClientStore {
  const s = new ClientStore();
  s.applyWelcome({ sessionId: "s", token: "t", role, serverVersion: "", renderer: "", dataset: info(timepoints), scene: scene(2, playing) });
  return s;
}

describe("time controls", () => {
  it("hide for a single timepoint and show the scene's timepoint while paused", () => {
    expect(timeView(store(1).state).visible).toBe(false);
    const view = timeView(store(10).state);
    expect(view).toMatchObject({ visible: true, editable: true, max: 9, value: 2, label: "3 / 10" });
    expect(view.playback).toEqual({ playing: false, fps: 8, loop: true });
  });

  it("follow the frames while playing and clamp to the series", () => {
    const s = store(10, "owner", true);
    s.setShownTimepoint(7);
    expect(timeView(s.state).value).toBe(7);
    s.setShownTimepoint(42); // a stale frame from a longer dataset never leaves the slider's range
    expect(timeView(s.state).value).toBe(9);
  });

  it("are read-only for viewers", () => {
    expect(timeView(store(10, "viewer").state).editable).toBe(false);
  });

  it("seek optimistically, clamped, and keep the local value against an older server echo", () => {
    const s = store(10);
    expect(s.seek(12.4, 1000)).toBe(9);
    expect(s.seek(-3, 1000)).toBe(0);
    expect(s.seek(4.6, 1000)).toBe(5);
    s.applySceneState(scene(2), 1000 + kLocalEditHoldMs / 2);
    expect(s.state.scene?.timepoint).toBe(5);
    s.applySceneState(scene(6), 1000 + kLocalEditHoldMs + 1);
    expect(s.state.scene?.timepoint).toBe(6);
  });

  it("edit playback with fps kept in 0.1..60", () => {
    const s = store(10);
    expect(s.editPlayback({ playing: true }, 0)).toEqual({ playing: true, fps: 8, loop: true });
    expect(s.editPlayback({ fps: 500 }, 0)?.fps).toBe(60);
    expect(s.editPlayback({ fps: 0 }, 0)?.fps).toBe(0.1);
    expect(s.editPlayback({ fps: Number.NaN }, 0)?.fps).toBe(0.1);
    expect(parseFps("12.5")).toBe(12.5);
    expect(parseFps("")).toBeNull();
    expect(parseFps("fast")).toBeNull();
    expect(parseFps("1000")).toBe(60);
  });

  it("read playback from the scene, with defaults for old servers", () => {
    expect(playbackFromProto(undefined)).toEqual({ playing: false, fps: 10, loop: true });
    const wire = pb.Scene.decode(pb.Scene.encode({ playback: { playing: true, fps: 4 } }).finish());
    expect(sceneFromProto(wire).playback).toEqual({ playing: true, fps: 4, loop: false });
    expect(sceneFromProto(pb.Scene.decode(pb.Scene.encode({ revision: 3 }).finish())).playback).toEqual({ playing: false, fps: 10, loop: true });
  });
});

describe("dataset browser", () => {
  it("describes datasets and marks the current one; viewers and unreadable files cannot open", () => {
    const list = datasetListFromProto(
      pb.DatasetList.create({
        entries: [
          { path: "series", folder: true, info: { sizeX: 24, sizeY: 16, sizeZ: 8, channelCount: 2, timepointCount: 6, dtype: "u16", voxelSizeUm: { x: 0.5, y: 0.5, z: 2 }, voxelSizeFromFile: true } },
          { path: "broken.tif", error: "broken.tif: not a TIFF file" },
          { path: "one.tif", info: { sizeX: 4, sizeY: 4, sizeZ: 1, channelCount: 1, timepointCount: 1, dtype: "u8" } },
        ],
        truncated: true,
      }),
    );
    expect(list.truncated).toBe(true);
    expect(describeDataset(list.entries[0]!.info!)).toBe("24×16×8 · 2 ch · 6 t · u16 · 0.5×0.5×2 µm");
    expect(describeDataset(list.entries[2]!.info!)).toBe("4×4×1 · 1 ch · 1 t · u8 · 1×1×1 µm (assumed)");
    const s = store(6);
    s.setDatasetList(list.entries, list.truncated);
    const rows = browserRows(s.state);
    expect(rows.map((r) => [r.title, r.openable, r.current])).toEqual([
      ["series/", true, true],
      ["broken.tif", false, false],
      ["one.tif", true, false],
    ]);
    expect(rows[1]!.detail).toBe("unreadable: broken.tif: not a TIFF file");
    const viewer = store(6, "viewer");
    viewer.setDatasetList(list.entries, false);
    expect(browserRows(viewer.state).every((r) => !r.openable)).toBe(true);
  });

  it("takes a dataset switch whole: new info, scene and camera, edits forgotten", () => {
    const s = store(6);
    s.editPlayback({ playing: true }, 0);
    s.setShownTimepoint(4);
    s.applyDatasetChange(info(1, "one"), scene(0, false, "one.tif"));
    expect(s.state.dataset?.name).toBe("one");
    expect(s.state.scene?.dataset).toBe("one.tif");
    expect(s.state.shownTimepoint).toBe(0);
    expect(timeView(s.state).visible).toBe(false);
  });
});
