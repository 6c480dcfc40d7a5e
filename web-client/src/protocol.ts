// The wire codec: one protobuf ClientMessage/ServerMessage per binary WebSocket message, and the
// conversions between protocol messages and the client's plain state types. Nothing else in the
// client touches generated protobuf classes.
import * as $protobuf from "protobufjs/minimal";
import { fluocast } from "./generated/fluocast.js";
import type { CameraState, Projection, Quat, Vec3 } from "./camera";
import type { ViewLayout } from "./views";

import pb = fluocast.v1;
export { pb };

// uint64 fields as plain numbers everywhere (sequence numbers and revisions stay far below 2^53),
// whether or not a Long implementation happens to be loadable.
($protobuf.util as { Long: unknown }).Long = undefined;
$protobuf.configure();

export function u64(value: unknown): number {
  if (typeof value === "number") return value;
  if (typeof value === "object" && value !== null && "toNumber" in value) {
    return (value as { toNumber(): number }).toNumber();
  }
  return Number(value ?? 0);
}

export function encodeClientMessage(message: pb.IClientMessage): Uint8Array {
  return pb.ClientMessage.encode(message).finish();
}

export type DecodeResult = { ok: true; message: pb.ServerMessage } | { ok: false; error: string };

export function decodeServerMessage(bytes: Uint8Array): DecodeResult {
  try {
    return { ok: true, message: pb.ServerMessage.decode(bytes) };
  } catch (e) {
    return { ok: false, error: e instanceof Error ? e.message : String(e) };
  }
}

// ---- plain state types ----

export interface Rgb {
  r: number;
  g: number;
  b: number;
}

// SPEC §2 per-channel transfer function (FluoRender's names), camelCase of the proto fields.
export interface ChannelParams {
  visible: boolean;
  color: Rgb;
  invert: boolean;
  lowThreshold: number;
  highThreshold: number;
  softThreshold: number;
  boundaryLow: number;
  boundaryHigh: number;
  boundaryMax: number;
  offsetLow: number;
  offsetHigh: number;
  gamma: number;
  alphaPower: number;
  luminance: number;
  alpha: number;
  shading: boolean;
  shadingStrength: number;
  shininess: number;
  // SPEC §4 the channel's 2D pass (composite/layered mixes and groups); absent = keep the server's.
  tone?: Tone;
}

// SPEC §4 tone mapping of a float image: gamma 0.05..20, luminance 0..1.99, equalization 0..1.
export interface Tone {
  gamma: number;
  luminance: number;
  equalization: number;
}

// SPEC §4 overlays on the view image; strengths 0..1 (0 = off), direction toward the light in degrees.
export interface Overlays {
  shading: number;
  shadow: number;
  shadowDirectionDeg: number;
}

// SPEC §3 channel group: its channels combine with its own mix and tone; `sync` holds the
// parameter families (kSyncFields bits) kept equal within the group by the server.
export interface ChannelGroup {
  name: string;
  channels: number[];
  mix: ChannelMix;
  tone: Tone;
  sync: number;
}

export const kSyncFields: readonly { bit: number; label: string }[] = [
  { bit: 1, label: "Threshold" },
  { bit: 2, label: "Boundary" },
  { bit: 4, label: "Saturation" },
  { bit: 8, label: "Gamma" },
  { bit: 16, label: "Alpha power" },
  { bit: 32, label: "Luminance" },
  { bit: 64, label: "Opacity" },
  { bit: 128, label: "Shading" },
  { bit: 256, label: "2D tone" },
  { bit: 512, label: "Invert" },
  { bit: 1024, label: "Visibility" },
];
export const kSyncAll = 2047;

export type RenderMode = "dvr" | "mip";

export type ChannelMix = "depth" | "composite" | "layered";
export type Colormap = "none" | "rainbow" | "hot" | "cool" | "diverging" | "monochrome";

// SPEC §5: per axis the kept slab [low, high] as fractions of the box; the rotation is kept as
// the server sent it (the panel edits the planes, not the rotation).
export interface ClipBox {
  low: Vec3;
  high: Vec3;
  rotation: Quat;
}

export interface ViewParams {
  mode: RenderMode;
  sampleDistanceVoxels: number;
  background: Rgb;
  depthCue: number;
  // Optional so a view made before these existed stays valid; absent fields are not sent, and the
  // server keeps its value.
  channelMix?: ChannelMix;
  colormap?: Colormap;
  toneGamma?: number;
  toneLuminance?: number;
  toneEqualization?: number; // sent with the view tone (a tone without it would turn equalization off)
  overlays?: Overlays;
  clip?: ClipBox;
}

export interface ChannelInfo {
  name: string;
  excitationNm: number;
  emissionNm: number;
  color: Rgb;
}

export interface DatasetInfo {
  name: string;
  format: string;
  size: { x: number; y: number; z: number };
  channelCount: number;
  timepointCount: number;
  dtype: string;
  significantBits: number;
  voxelSizeUm: Vec3;
  voxelSizeFromFile: boolean;
  channels: ChannelInfo[];
}

// Time series playback (part of the scene): fps 0.1..60.
export interface Playback {
  playing: boolean;
  fps: number;
  loop: boolean;
}

export interface SceneSnapshot {
  revision: number;
  dataset: string;
  timepoint: number;
  channels: ChannelParams[];
  view: ViewParams;
  camera: CameraState;
  playback?: Playback; // absent from servers without time series support: paused
  // SPEC §3 views tiled into the frame: view 0 is `view` + `camera`, views 1.. are extraViews
  // (their camera's viewId is the view's index). Absent = one view.
  layout?: ViewLayout;
  cameraSync?: boolean;
  extraViews?: { view: ViewParams; camera: CameraState }[];
  groups?: ChannelGroup[]; // absent from older servers: none
}

// One dataset under the server's data roots (ListDatasets / GET /api/datasets).
export interface DatasetEntry {
  path: string; // root-relative: what OpenDataset takes
  folder: boolean;
  info: DatasetInfo | null; // null when the server could not read its metadata
  error: string;
}

// SPEC §2 defaults (the same as core::ChannelParams), used when a field is missing.
export function defaultChannelParams(): ChannelParams {
  return {
    visible: true,
    color: { r: 1, g: 1, b: 1 },
    invert: false,
    lowThreshold: 0,
    highThreshold: 1,
    softThreshold: 0,
    boundaryLow: 0,
    boundaryHigh: 0.5,
    boundaryMax: 0.5,
    offsetLow: 0,
    offsetHigh: 1,
    gamma: 1,
    alphaPower: 1,
    luminance: 1,
    alpha: 1,
    shading: false,
    shadingStrength: 0.5,
    shininess: 10,
  };
}

function rgb(c: pb.IColor | null | undefined, fallback: Rgb): Rgb {
  if (c === null || c === undefined) return { ...fallback };
  return { r: c.r ?? 0, g: c.g ?? 0, b: c.b ?? 0 };
}

function vec3(v: pb.IVec3 | null | undefined): Vec3 {
  return { x: v?.x ?? 0, y: v?.y ?? 0, z: v?.z ?? 0 };
}

function quat(q: pb.IQuat | null | undefined): Quat {
  if (q === null || q === undefined) return { w: 1, x: 0, y: 0, z: 0 };
  return { w: q.w ?? 0, x: q.x ?? 0, y: q.y ?? 0, z: q.z ?? 0 };
}

export function cameraToProto(c: CameraState): pb.ICamera {
  return {
    viewId: c.viewId,
    target: { ...c.target },
    orientation: { ...c.orientation },
    distance: c.distance,
    fovYDeg: c.fovYDeg,
    orthoHeightUm: c.orthoHeightUm,
    projection: c.projection === "perspective" ? pb.Projection.PROJECTION_PERSPECTIVE : pb.Projection.PROJECTION_ORTHOGRAPHIC,
  };
}

export function cameraFromProto(p: pb.ICamera | null | undefined): CameraState {
  const projection: Projection = p?.projection === pb.Projection.PROJECTION_PERSPECTIVE ? "perspective" : "orthographic";
  return {
    viewId: p?.viewId ?? 0,
    target: vec3(p?.target),
    orientation: quat(p?.orientation),
    distance: p?.distance || 100,
    fovYDeg: p?.fovYDeg || 30,
    orthoHeightUm: p?.orthoHeightUm || 100,
    projection,
  };
}

export function channelToProto(c: ChannelParams): pb.IChannelParams {
  return { ...c, color: { ...c.color } };
}

export function channelFromProto(p: pb.IChannelParams | null | undefined): ChannelParams {
  const d = defaultChannelParams();
  if (p === null || p === undefined) return d;
  return {
    visible: p.visible ?? d.visible,
    color: rgb(p.color, d.color),
    invert: p.invert ?? d.invert,
    lowThreshold: p.lowThreshold ?? d.lowThreshold,
    highThreshold: p.highThreshold ?? d.highThreshold,
    softThreshold: p.softThreshold ?? d.softThreshold,
    boundaryLow: p.boundaryLow ?? d.boundaryLow,
    boundaryHigh: p.boundaryHigh ?? d.boundaryHigh,
    boundaryMax: p.boundaryMax ?? d.boundaryMax,
    offsetLow: p.offsetLow ?? d.offsetLow,
    offsetHigh: p.offsetHigh ?? d.offsetHigh,
    gamma: p.gamma ?? d.gamma,
    alphaPower: p.alphaPower ?? d.alphaPower,
    luminance: p.luminance ?? d.luminance,
    alpha: p.alpha ?? d.alpha,
    shading: p.shading ?? d.shading,
    shadingStrength: p.shadingStrength ?? d.shadingStrength,
    shininess: p.shininess ?? d.shininess,
    ...(p.tone ? { tone: toneFromProto(p.tone) } : {}),
  };
}

export function toneFromProto(t: pb.IToneParams | null | undefined): Tone {
  return { gamma: t?.gamma || 1, luminance: t?.luminance ?? 1, equalization: t?.equalization ?? 0 };
}

export function groupsFromProto(groups: pb.IChannelGroup[] | null | undefined): ChannelGroup[] {
  return (groups ?? []).map((g) => ({
    name: g.name ?? "",
    channels: [...(g.channels ?? [])],
    mix: kChannelMixes[(g.mix ?? 0) - 1] ?? "depth",
    tone: toneFromProto(g.tone),
    sync: g.sync ?? 0,
  }));
}

export function groupsToProto(groups: readonly ChannelGroup[]): pb.IChannelGroup[] {
  return groups.map((g) => ({
    name: g.name,
    channels: [...g.channels],
    mix: kChannelMixes.indexOf(g.mix) + 1,
    tone: { ...g.tone },
    sync: g.sync,
  }));
}

const kChannelMixes: readonly ChannelMix[] = ["depth", "composite", "layered"];
const kColormaps: readonly Colormap[] = ["none", "rainbow", "hot", "cool", "diverging", "monochrome"];

export function viewToProto(v: ViewParams, camera: CameraState): pb.IViewParams {
  const out: pb.IViewParams = {
    viewId: camera.viewId,
    mode: v.mode === "mip" ? pb.RenderMode.RENDER_MODE_MIP : pb.RenderMode.RENDER_MODE_DVR,
    sampleDistanceVoxels: v.sampleDistanceVoxels,
    background: { ...v.background },
    depthCue: v.depthCue,
    camera: cameraToProto(camera),
  };
  // Enum values follow the lists above, after UNSPECIFIED (= keep the server's value).
  if (v.channelMix !== undefined) out.channelMix = kChannelMixes.indexOf(v.channelMix) + 1;
  if (v.colormap !== undefined) out.colormap = kColormaps.indexOf(v.colormap) + 1;
  if (v.toneGamma !== undefined && v.toneLuminance !== undefined) {
    out.tone = { gamma: v.toneGamma, luminance: v.toneLuminance, equalization: v.toneEqualization ?? 0 };
  }
  if (v.overlays !== undefined) out.overlays = { ...v.overlays };
  if (v.clip !== undefined) out.clip = { low: { ...v.clip.low }, high: { ...v.clip.high }, rotation: { ...v.clip.rotation } };
  return out;
}

export function viewFromProto(p: pb.IViewParams | null | undefined): ViewParams {
  return {
    mode: p?.mode === pb.RenderMode.RENDER_MODE_MIP ? "mip" : "dvr",
    sampleDistanceVoxels: p?.sampleDistanceVoxels || 0.5,
    background: rgb(p?.background, { r: 0, g: 0, b: 0 }),
    depthCue: p?.depthCue ?? 0,
    channelMix: kChannelMixes[(p?.channelMix ?? 0) - 1] ?? "depth",
    colormap: kColormaps[(p?.colormap ?? 0) - 1] ?? "none",
    toneGamma: p?.tone ? p.tone.gamma || 1 : 1,
    toneLuminance: p?.tone ? p.tone.luminance ?? 1 : 1,
    toneEqualization: p?.tone?.equalization ?? 0,
    overlays: {
      shading: p?.overlays?.shading ?? 0,
      shadow: p?.overlays?.shadow ?? 0,
      shadowDirectionDeg: p?.overlays ? p.overlays.shadowDirectionDeg ?? 135 : 135,
    },
    clip: p?.clip
      ? { low: vec3(p.clip.low), high: p.clip.high ? vec3(p.clip.high) : { x: 1, y: 1, z: 1 }, rotation: quat(p.clip.rotation) }
      : { low: { x: 0, y: 0, z: 0 }, high: { x: 1, y: 1, z: 1 }, rotation: { w: 1, x: 0, y: 0, z: 0 } },
  };
}

export function sceneFromProto(p: pb.IScene | null | undefined): SceneSnapshot {
  return {
    revision: u64(p?.revision),
    dataset: p?.dataset ?? "",
    timepoint: p?.timepoint ?? 0,
    channels: (p?.channels ?? []).map((c) => channelFromProto(c)),
    view: viewFromProto(p?.view),
    camera: cameraFromProto(p?.view?.camera),
    playback: playbackFromProto(p?.playback),
    layout: layoutFromProto(p?.layout),
    cameraSync: p?.cameraSync ?? false,
    extraViews: (p?.extraViews ?? []).map((v) => ({ view: viewFromProto(v), camera: cameraFromProto(v.camera) })),
    groups: groupsFromProto(p?.groups),
  };
}

export function layoutFromProto(layout: pb.ViewLayout | null | undefined): ViewLayout {
  switch (layout) {
    case pb.ViewLayout.VIEW_LAYOUT_SIDE_BY_SIDE:
      return "side-by-side";
    case pb.ViewLayout.VIEW_LAYOUT_QUAD:
      return "quad";
    default:
      return "single";
  }
}

export function layoutToProto(layout: ViewLayout): pb.ViewLayout {
  switch (layout) {
    case "single":
      return pb.ViewLayout.VIEW_LAYOUT_SINGLE;
    case "side-by-side":
      return pb.ViewLayout.VIEW_LAYOUT_SIDE_BY_SIDE;
    case "quad":
      return pb.ViewLayout.VIEW_LAYOUT_QUAD;
  }
}

// SetViewLayout: the layout and/or camera sync (an absent part keeps the server's value).
export function viewLayoutMessage(change: { layout?: ViewLayout; cameraSync?: boolean }): pb.IClientMessage {
  const set: pb.ISetViewLayout = {};
  if (change.layout !== undefined) set.layout = layoutToProto(change.layout);
  if (change.cameraSync !== undefined) set.cameraSync = change.cameraSync;
  return { setViewLayout: set };
}

export function playbackFromProto(p: pb.IPlayback | null | undefined): Playback {
  return { playing: p?.playing ?? false, fps: p?.fps || 10, loop: p?.loop ?? true };
}

export function playbackToProto(p: Playback): pb.IPlayback {
  return { playing: p.playing, fps: p.fps, loop: p.loop };
}

export function datasetListFromProto(p: pb.IDatasetList | null | undefined): { entries: DatasetEntry[]; truncated: boolean } {
  return {
    entries: (p?.entries ?? []).map((e) => ({
      path: e.path ?? "",
      folder: e.folder ?? false,
      info: e.error ? null : datasetFromProto(e.info),
      error: e.error ?? "",
    })),
    truncated: p?.truncated ?? false,
  };
}

export function datasetFromProto(p: pb.IDatasetInfo | null | undefined): DatasetInfo {
  const voxel = vec3(p?.voxelSizeUm);
  return {
    name: p?.name ?? "",
    format: p?.format ?? "",
    size: { x: p?.sizeX ?? 0, y: p?.sizeY ?? 0, z: p?.sizeZ ?? 0 },
    channelCount: p?.channelCount ?? 0,
    timepointCount: p?.timepointCount ?? 0,
    dtype: p?.dtype ?? "",
    significantBits: p?.significantBits ?? 0,
    voxelSizeUm: { x: voxel.x || 1, y: voxel.y || 1, z: voxel.z || 1 },
    voxelSizeFromFile: p?.voxelSizeFromFile ?? false,
    channels: (p?.channels ?? []).map((c) => ({
      name: c.name ?? "",
      excitationNm: c.excitationNm ?? 0,
      emissionNm: c.emissionNm ?? 0,
      color: rgb(c.color, { r: 1, g: 1, b: 1 }),
    })),
  };
}

// The dataset's physical box in µm (what standard views frame).
export function datasetExtentUm(d: DatasetInfo): Vec3 {
  return { x: d.size.x * d.voxelSizeUm.x, y: d.size.y * d.voxelSizeUm.y, z: d.size.z * d.voxelSizeUm.z };
}

export function qualityTierName(tier: pb.QualityTier | null | undefined): string {
  switch (tier) {
    case pb.QualityTier.QUALITY_TIER_INTERACTIVE:
      return "interactive";
    case pb.QualityTier.QUALITY_TIER_STILL:
      return "still";
    default:
      return "—";
  }
}
