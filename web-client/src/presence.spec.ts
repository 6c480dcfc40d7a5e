import { describe, expect, it } from "vitest";
import { actionMessage, actionsFor, mayChangeQuality, mayMoveCamera, presenceFromProto, qualityFromProto, self, settingsMessage, type Participant } from "./presence";
import { decodeServerMessage, encodeClientMessage, pb } from "./protocol";
import { ClientStore } from "./store";
import { defaultCamera } from "./camera";

const viewer: Participant = { clientId: 7, name: "guest", role: "viewer", presenter: false, independent: false };
const controller: Participant = { ...viewer, clientId: 8, role: "controller" };
const owner: Participant = { ...viewer, clientId: 1, role: "owner", presenter: true };

describe("presence", () => {
  it("decodes the server's presence list", () => {
    const bytes = pb.ServerMessage.encode({
      presence: {
        clients: [
          { clientId: 1, name: "a", role: pb.Role.ROLE_OWNER, presenter: true },
          { clientId: 2, name: "b", role: pb.Role.ROLE_VIEWER, independent: true },
        ],
        presenterId: 1,
        independentViews: 1,
        maxIndependentViews: 4,
      },
    }).finish();
    const decoded = decodeServerMessage(bytes);
    expect(decoded.ok).toBe(true);
    if (!decoded.ok || !decoded.message.presence) return;
    const p = presenceFromProto(decoded.message.presence);
    expect(p.participants).toEqual([
      { clientId: 1, name: "a", role: "owner", presenter: true, independent: false },
      { clientId: 2, name: "b", role: "viewer", presenter: false, independent: true },
    ]);
    expect(p.presenterId).toBe(1);
    expect(p.maxIndependentViews).toBe(4);
    expect(self(p, 2)?.independent).toBe(true);
    expect(self(p, 99)).toBeNull();
  });

  it("offers hand-over buttons to the owner only", () => {
    expect(actionsFor("viewer", 7, controller)).toEqual([]);
    expect(actionsFor("controller", 8, viewer)).toEqual([]);
    expect(actionsFor("owner", 1, viewer)).toEqual(["grant"]);
    expect(actionsFor("owner", 1, controller)).toEqual(["revoke", "present"]);
    expect(actionsFor("owner", 1, owner)).toEqual(["unpresent"]);  // no grant/revoke on itself
    expect(actionMessage("grant", 7)).toEqual({ grantControl: { clientId: 7 } });
    expect(actionMessage("unpresent", 7)).toEqual({ setPresenter: { clientId: 0 } });
    // The messages encode (the oneof fields exist in the generated code).
    expect(encodeClientMessage({ seq: 3, ...actionMessage("revoke", 7) }).length).toBeGreaterThan(2);
  });

  it("knows who may move the camera and change the quality", () => {
    expect(mayMoveCamera("viewer", false, 0, 7)).toBe(false);
    expect(mayMoveCamera("viewer", true, 0, 7)).toBe(true);  // its own camera
    expect(mayMoveCamera("controller", false, 0, 8)).toBe(true);
    expect(mayMoveCamera("controller", false, 1, 8)).toBe(false);  // someone else presents
    expect(mayMoveCamera("owner", false, 1, 1)).toBe(true);
    expect(mayChangeQuality("viewer", false)).toBe(false);
    expect(mayChangeQuality("viewer", true)).toBe(true);
    expect(mayChangeQuality("controller", false)).toBe(true);
  });

  it("validates quality settings and sends only the changed fields", () => {
    expect(settingsMessage({ stillJpegQuality: 80 })).toEqual({ ok: true, message: { stillJpegQuality: 80 } });
    expect(settingsMessage({ frameBudgetMs: 2 }).ok).toBe(false);
    expect(settingsMessage({ frameBudgetMs: Number.NaN }).ok).toBe(false);
    expect(settingsMessage({ stillDelayMs: 20000 }).ok).toBe(false);
    expect(settingsMessage({ stillDelayMs: 1.5 }).ok).toBe(false);
    expect(settingsMessage({ stillJpegQuality: 0 }).ok).toBe(false);
    expect(settingsMessage({ adaptive: false })).toEqual({ ok: true, message: { adaptive: false } });
    // proto3 optional: an explicit false / 0 survives encoding (absent means "keep").
    const bytes = encodeClientMessage({ seq: 1, clientSettings: { adaptive: false, stillDelayMs: 0 } });
    const back = pb.ClientMessage.decode(bytes);
    expect(back.clientSettings?.adaptive).toBe(false);
    expect(back.clientSettings?.stillDelayMs).toBe(0);
    expect(qualityFromProto({ frameBudgetMs: 50, stillDelayMs: 0, adaptive: false, stillJpegQuality: 90 })).toEqual({
      frameBudgetMs: 50, stillDelayMs: 0, adaptive: false, stillJpegQuality: 90, stillLossless: false,
    });
  });

  it("asks for lossless (PNG) stills and reads the codec back", () => {
    expect(settingsMessage({ stillLossless: true })).toEqual({ ok: true, message: { stillCodec: pb.FrameCodec.FRAME_CODEC_PNG } });
    expect(settingsMessage({ stillLossless: false })).toEqual({ ok: true, message: { stillCodec: pb.FrameCodec.FRAME_CODEC_JPEG } });
    // JPEG is the enum's 0: it must still travel explicitly (proto3 optional), or "back to JPEG" is lost.
    const back = pb.ClientMessage.decode(encodeClientMessage({ seq: 1, clientSettings: { stillCodec: pb.FrameCodec.FRAME_CODEC_JPEG } }));
    expect(back.clientSettings?.stillCodec).toBe(pb.FrameCodec.FRAME_CODEC_JPEG);
    expect(qualityFromProto({ stillCodec: pb.FrameCodec.FRAME_CODEC_PNG }).stillLossless).toBe(true);
  });
});

describe("store with presence", () => {
  const scene = (yaw: number) => ({
    revision: 1,
    dataset: "demo",
    timepoint: 0,
    channels: [],
    view: { mode: "dvr" as const, sampleDistanceVoxels: 1, background: { r: 0, g: 0, b: 0 }, depthCue: 0 },
    camera: { ...defaultCamera(), distance: 100 + yaw },
  });

  function joined(): ClientStore {
    const store = new ClientStore();
    store.applyWelcome({
      sessionId: "s", token: "t", role: "viewer", serverVersion: "", renderer: "",
      dataset: null as never, scene: scene(0) as never, clientId: 7,
    });
    return store;
  }

  it("takes its role from its own presence entry (hand-over)", () => {
    const store = joined();
    store.applyPresence({ participants: [owner, { ...viewer, role: "controller" }], presenterId: 1, independentViews: 0, maxIndependentViews: 4 });
    expect(store.state.role).toBe("controller");
  });

  it("keeps its own camera while independent and returns to the shared one on follow", () => {
    const store = joined();
    store.applyPresence({ participants: [owner, { ...viewer, independent: true }], presenterId: 0, independentViews: 1, maxIndependentViews: 4 });
    expect(store.independent).toBe(true);
    store.setCamera({ ...defaultCamera(), distance: 42 }, 0);
    store.applySceneState(scene(5) as never, 10_000);
    expect(store.state.camera.distance).toBe(42);  // not the shared camera
    expect(store.state.scene?.camera.distance).toBe(105);
    store.applyPresence({ participants: [owner, viewer], presenterId: 0, independentViews: 0, maxIndependentViews: 4 });
    expect(store.independent).toBe(false);
    expect(store.state.camera.distance).toBe(105);
  });
});
