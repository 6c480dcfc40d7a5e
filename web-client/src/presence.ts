// Who is in the session (issue #5): the presence list as plain state, what this client may do
// about it (only the owner hands over control), and the quality settings of this client's view.
// Pure functions: the panels render from them and app.ts sends what they build.
import { pb, u64 } from "./protocol";

export type RoleName = "owner" | "controller" | "viewer" | "";

export interface Participant {
  clientId: number;
  name: string;
  role: RoleName;
  presenter: boolean;
  independent: boolean;
}

export interface PresenceState {
  participants: Participant[];
  presenterId: number; // 0: none
  independentViews: number;
  maxIndependentViews: number;
}

export interface QualitySettings {
  frameBudgetMs: number;
  stillDelayMs: number;
  adaptive: boolean;
  stillJpegQuality: number;
  stillLossless: boolean;  // stills as PNG (exact pixels; larger than JPEG)
}

// The server's accepted ranges (it answers anything else with invalid_argument).
export const kQualityLimits = {
  frameBudgetMs: { min: 5, max: 1000 },
  stillDelayMs: { min: 0, max: 10000 },
  stillJpegQuality: { min: 1, max: 100 },
} as const;

export function roleName(role: number | null | undefined): RoleName {
  switch (role) {
    case pb.Role.ROLE_OWNER:
      return "owner";
    case pb.Role.ROLE_CONTROLLER:
      return "controller";
    case pb.Role.ROLE_VIEWER:
      return "viewer";
    default:
      return "";
  }
}

export function presenceFromProto(list: pb.IPresenceList): PresenceState {
  return {
    participants: (list.clients ?? []).map((c) => ({
      clientId: u64(c.clientId),
      name: c.name ?? "",
      role: roleName(c.role),
      presenter: c.presenter ?? false,
      independent: c.independent ?? false,
    })),
    presenterId: u64(list.presenterId),
    independentViews: list.independentViews ?? 0,
    maxIndependentViews: list.maxIndependentViews ?? 0,
  };
}

export function qualityFromProto(s: pb.IClientSettings): QualitySettings {
  return {
    frameBudgetMs: s.frameBudgetMs ?? 33,
    stillDelayMs: s.stillDelayMs ?? 150,
    adaptive: s.adaptive ?? true,
    stillJpegQuality: s.stillJpegQuality ?? 95,
    stillLossless: s.stillCodec === pb.FrameCodec.FRAME_CODEC_PNG,
  };
}

export function self(presence: PresenceState | null, clientId: number): Participant | null {
  return presence?.participants.find((p) => p.clientId === clientId) ?? null;
}

// The buttons the owner sees next to another participant.
export type ParticipantAction = "grant" | "revoke" | "present" | "unpresent";

export function actionsFor(myRole: RoleName, myId: number, other: Participant): ParticipantAction[] {
  if (myRole !== "owner") return [];
  const actions: ParticipantAction[] = [];
  if (other.clientId !== myId) {
    if (other.role === "viewer") actions.push("grant");
    if (other.role === "controller") actions.push("revoke");
  }
  if (other.role !== "viewer") actions.push(other.presenter ? "unpresent" : "present");
  return actions;
}

export function actionMessage(action: ParticipantAction, clientId: number): Omit<pb.IClientMessage, "seq"> {
  switch (action) {
    case "grant":
      return { grantControl: { clientId } };
    case "revoke":
      return { revokeControl: { clientId } };
    case "present":
      return { setPresenter: { clientId } };
    case "unpresent":
      return { setPresenter: { clientId: 0 } };
  }
}

// Whether this client may move the camera it is looking through: its own when independent,
// the shared one when it steers and nobody else presents.
export function mayMoveCamera(role: RoleName, independent: boolean, presenterId: number, myId: number): boolean {
  if (independent) return true;
  if (role === "viewer" || role === "") return false;
  return presenterId === 0 || presenterId === myId;
}

// May this client change the quality settings of the view it looks at?
export function mayChangeQuality(role: RoleName, independent: boolean): boolean {
  return independent || role === "owner" || role === "controller";
}

export type SettingsCheck = { ok: true; message: pb.IClientSettings } | { ok: false; error: string };

// Only the changed fields travel (absent fields keep the server's value); out-of-range values are
// caught here so the user sees why before the server refuses.
export function settingsMessage(change: Partial<QualitySettings>): SettingsCheck {
  const message: pb.IClientSettings = {};
  const inRange = (v: number, r: { min: number; max: number }) => Number.isFinite(v) && v >= r.min && v <= r.max;
  if (change.frameBudgetMs !== undefined) {
    if (!inRange(change.frameBudgetMs, kQualityLimits.frameBudgetMs)) return { ok: false, error: "frame budget must be 5–1000 ms" };
    message.frameBudgetMs = change.frameBudgetMs;
  }
  if (change.stillDelayMs !== undefined) {
    if (!inRange(change.stillDelayMs, kQualityLimits.stillDelayMs) || !Number.isInteger(change.stillDelayMs)) {
      return { ok: false, error: "still delay must be a whole number of ms, 0–10000" };
    }
    message.stillDelayMs = change.stillDelayMs;
  }
  if (change.adaptive !== undefined) message.adaptive = change.adaptive;
  if (change.stillJpegQuality !== undefined) {
    if (!inRange(change.stillJpegQuality, kQualityLimits.stillJpegQuality) || !Number.isInteger(change.stillJpegQuality)) {
      return { ok: false, error: "still JPEG quality must be a whole number, 1–100" };
    }
    message.stillJpegQuality = change.stillJpegQuality;
  }
  if (change.stillLossless !== undefined) {
    message.stillCodec = change.stillLossless ? pb.FrameCodec.FRAME_CODEC_PNG : pb.FrameCodec.FRAME_CODEC_JPEG;
  }
  return { ok: true, message };
}
