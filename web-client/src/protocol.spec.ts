import { describe, expect, it } from "vitest";
import { defaultCamera, orbit } from "./camera";
import {
  cameraFromProto,
  cameraToProto,
  channelFromProto,
  channelToProto,
  datasetExtentUm,
  datasetFromProto,
  decodeServerMessage,
  defaultChannelParams,
  encodeClientMessage,
  pb,
  sceneFromProto,
  u64,
  viewFromProto,
  viewToProto,
} from "./protocol";

describe("wire codec", () => {
  it("round-trips a Hello envelope with its seq", () => {
    const bytes = encodeClientMessage({ seq: 1, hello: { sessionId: "", token: "", clientName: "test" } });
    const back = pb.ClientMessage.decode(bytes);
    expect(back.msg).toBe("hello");
    expect(u64(back.seq)).toBe(1);
    expect(back.hello?.clientName).toBe("test");
  });

  it("round-trips a Camera envelope through the plain camera state", () => {
    const camera = orbit({ ...defaultCamera(), projection: "perspective", distance: 321 }, 0.3, -0.2);
    const bytes = encodeClientMessage({ seq: 2 ** 40, camera: cameraToProto(camera) });
    const back = pb.ClientMessage.decode(bytes);
    expect(back.msg).toBe("camera");
    expect(u64(back.seq)).toBe(2 ** 40);
    const again = cameraFromProto(back.camera);
    expect(again.projection).toBe("perspective");
    expect(again.distance).toBe(321);
    expect(again.orientation.w).toBeCloseTo(camera.orientation.w, 12);
    expect(again.orientation.y).toBeCloseTo(camera.orientation.y, 12);
  });

  it("decodes a Frame with its 64-bit fields as numbers", () => {
    const jpeg = new Uint8Array([0xff, 0xd8, 0xff, 0xd9]);
    const bytes = pb.ServerMessage.encode({
      frame: { viewId: 0, seq: 7, jpeg, sceneRevision: 3, tier: pb.QualityTier.QUALITY_TIER_STILL, width: 64, height: 32, inputSeq: 5 },
    }).finish();
    const result = decodeServerMessage(bytes);
    expect(result.ok).toBe(true);
    if (!result.ok) return;
    const frame = result.message.frame;
    expect(result.message.msg).toBe("frame");
    expect(u64(frame?.seq)).toBe(7);
    expect(u64(frame?.inputSeq)).toBe(5);
    expect(Array.from(frame?.jpeg ?? [])).toEqual([0xff, 0xd8, 0xff, 0xd9]);
  });

  it("reports garbage as an error value instead of throwing", () => {
    const result = decodeServerMessage(new Uint8Array([0x0a, 0xff, 0xff, 0xff, 0xff, 0x0f]));
    expect(result.ok).toBe(false);
    if (!result.ok) expect(result.error.length).toBeGreaterThan(0);
  });
});

describe("state conversions", () => {
  it("fills missing channel fields with SPEC defaults and round-trips all fields", () => {
    expect(channelFromProto(undefined)).toEqual(defaultChannelParams());
    const params = { ...defaultChannelParams(), gamma: 2, lowThreshold: 0.1, color: { r: 0, g: 1, b: 0.5 }, visible: false };
    const wire = pb.ChannelParams.decode(pb.ChannelParams.encode(channelToProto(params)).finish());
    const back = channelFromProto(wire);
    expect(back.gamma).toBe(2);
    expect(back.lowThreshold).toBeCloseTo(0.1, 6);
    expect(back.visible).toBe(false);
    expect(back.color).toEqual({ r: 0, g: 1, b: 0.5 });
  });

  it("maps render modes both ways", () => {
    const wire = viewToProto({ mode: "mip", sampleDistanceVoxels: 1, background: { r: 0, g: 0, b: 0 }, depthCue: 0 }, defaultCamera());
    expect(wire.mode).toBe(pb.RenderMode.RENDER_MODE_MIP);
    expect(viewFromProto(wire).mode).toBe("mip");
    expect(viewFromProto({ mode: pb.RenderMode.RENDER_MODE_DVR }).mode).toBe("dvr");
  });

  it("carries channel mix, colormap, view tone and clipping, and leaves them out when unknown", () => {
    const camera = defaultCamera();
    const plain = viewToProto({ mode: "dvr", sampleDistanceVoxels: 1, background: { r: 0, g: 0, b: 0 }, depthCue: 0 }, camera);
    expect(plain.channelMix).toBeUndefined();
    expect(plain.colormap).toBeUndefined();
    expect(plain.tone).toBeUndefined();
    expect(plain.clip).toBeUndefined();
    const clip = { low: { x: 0.1, y: 0, z: 0.2 }, high: { x: 0.9, y: 1, z: 0.5 }, rotation: { w: 1, x: 0, y: 0, z: 0 } };
    const wire = viewToProto(
      { mode: "mip", sampleDistanceVoxels: 1, background: { r: 0, g: 0, b: 0 }, depthCue: 0,
        channelMix: "layered", colormap: "hot", toneGamma: 2, toneLuminance: 1.5, clip },
      camera,
    );
    expect(wire.channelMix).toBe(pb.ChannelMix.CHANNEL_MIX_LAYERED);
    expect(wire.colormap).toBe(pb.Colormap.COLORMAP_HOT);
    const back = viewFromProto(pb.ViewParams.decode(pb.ViewParams.encode(wire).finish()));
    expect(back.channelMix).toBe("layered");
    expect(back.colormap).toBe("hot");
    expect(back.toneGamma).toBe(2);
    expect(back.toneLuminance).toBe(1.5);
    expect(back.clip?.low.x).toBeCloseTo(0.1, 6);
    expect(back.clip?.high.z).toBeCloseTo(0.5, 6);
    // An older server sends none of them: the client shows the defaults.
    const old = viewFromProto({ mode: pb.RenderMode.RENDER_MODE_DVR });
    expect(old.channelMix).toBe("depth");
    expect(old.colormap).toBe("none");
    expect(old.clip?.high).toEqual({ x: 1, y: 1, z: 1 });
  });

  it("reads a scene and a dataset", () => {
    const scene = sceneFromProto({
      revision: 9,
      dataset: "demo",
      channels: [{ gamma: 1.5 }, {}],
      view: { mode: pb.RenderMode.RENDER_MODE_MIP, camera: { distance: 50, projection: pb.Projection.PROJECTION_PERSPECTIVE } },
    });
    expect(scene.revision).toBe(9);
    expect(scene.channels).toHaveLength(2);
    expect(scene.channels[0]?.gamma).toBe(1.5);
    expect(scene.view.mode).toBe("mip");
    expect(scene.camera.distance).toBe(50);
    expect(scene.camera.projection).toBe("perspective");

    const info = datasetFromProto({ name: "demo", sizeX: 256, sizeY: 256, sizeZ: 64, voxelSizeUm: { x: 0.4, y: 0.4, z: 1.2 } });
    const extent = datasetExtentUm(info);
    expect(extent.x).toBeCloseTo(102.4);
    expect(extent.z).toBeCloseTo(76.8);
    // A missing voxel size counts as 1 µm, never 0.
    expect(datasetFromProto({ sizeX: 2 }).voxelSizeUm).toEqual({ x: 1, y: 1, z: 1 });
  });
});
