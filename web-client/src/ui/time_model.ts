// What the time controls and the dataset browser show, computed from the store alone (no DOM),
// so the rules are testable: the slider follows the frames while playing and the scene (with
// optimistic seeks) while paused; single-timepoint datasets hide the controls; viewers see but
// cannot change.
import type { DatasetEntry, DatasetInfo, Playback } from "../protocol";
import type { ClientState } from "../store";

export const kDefaultPlayback: Playback = { playing: false, fps: 10, loop: true };
export const kMinFps = 0.1;
export const kMaxFps = 60;

export interface TimeView {
  visible: boolean; // more than one timepoint
  editable: boolean; // owner/controller
  max: number; // last timepoint index
  value: number; // timepoint the slider shows
  label: string; // "3 / 10"
  playback: Playback;
}

export function timeView(state: Readonly<ClientState>): TimeView {
  const count = state.dataset?.timepointCount ?? 0;
  const playback = state.scene?.playback ?? kDefaultPlayback;
  const raw = playback.playing ? state.shownTimepoint : state.scene?.timepoint ?? 0;
  const max = Math.max(0, count - 1);
  const value = Math.min(Math.max(raw, 0), max);
  return {
    visible: count > 1,
    editable: state.role !== "viewer" && state.role !== "",
    max,
    value,
    label: count > 0 ? `${value + 1} / ${count}` : "—",
    playback: { ...playback },
  };
}

// A typed fps value, or null when it is not a number; in range otherwise.
export function parseFps(text: string): number | null {
  if (text.trim() === "") return null;
  const v = Number(text);
  if (!Number.isFinite(v)) return null;
  return Math.min(Math.max(v, kMinFps), kMaxFps);
}

function formatUm(v: number): string {
  return Number.isInteger(v) ? String(v) : v.toPrecision(3).replace(/\.?0+$/, "");
}

// One line of facts about a listed dataset: "24×16×8 · 2 ch · 6 t · u16 · 0.5×0.5×2 µm".
export function describeDataset(info: DatasetInfo): string {
  const voxel = info.voxelSizeUm;
  const size = `${info.size.x}×${info.size.y}×${info.size.z}`;
  const um = `${formatUm(voxel.x)}×${formatUm(voxel.y)}×${formatUm(voxel.z)} µm${info.voxelSizeFromFile ? "" : " (assumed)"}`;
  return [size, `${info.channelCount} ch`, `${info.timepointCount} t`, info.dtype, um].join(" · ");
}

export interface BrowserRow {
  path: string;
  title: string;
  detail: string;
  openable: boolean; // readable, and the user may open datasets
  current: boolean; // the dataset the session shows
}

export function browserRows(state: Readonly<ClientState>): BrowserRow[] {
  const mayOpen = state.role === "owner" || state.role === "controller";
  const current = state.scene?.dataset ?? "";
  return (state.datasets ?? []).map((e: DatasetEntry) => ({
    path: e.path,
    title: e.folder ? `${e.path}/` : e.path,
    detail: e.info !== null ? describeDataset(e.info) : `unreadable: ${e.error || "unknown error"}`,
    openable: mayOpen && e.info !== null,
    current: e.path === current,
  }));
}
