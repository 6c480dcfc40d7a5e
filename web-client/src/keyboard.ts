// Keyboard shortcuts: one table that drives both the key handler and the help overlay.

export type Command =
  | "help"
  | "toggle-panel"
  | "toggle-mode"
  | "toggle-projection"
  | "reset-view"
  | "view-top"
  | "view-bottom"
  | "view-front"
  | "view-back"
  | "view-left"
  | "view-right"
  | "orbit-left"
  | "orbit-right"
  | "orbit-up"
  | "orbit-down"
  | "zoom-in"
  | "zoom-out"
  | "next-channel"
  | "previous-channel"
  | "toggle-channel"
  | "save-image"
  | "copy-link"
  | "export-movie"
  | "toggle-probe"
  | "histogram-log"
  | "cancel-job";

export interface Shortcut {
  keys: string[]; // KeyboardEvent.key values
  command: Command;
  description: string;
}

export const kShortcuts: readonly Shortcut[] = [
  { keys: ["?"], command: "help", description: "Show or hide this help" },
  { keys: ["p"], command: "toggle-panel", description: "Show or hide the side panel" },
  { keys: ["m"], command: "toggle-mode", description: "Switch between DVR and MIP" },
  { keys: ["o"], command: "toggle-projection", description: "Switch orthographic / perspective" },
  { keys: ["r", "0"], command: "reset-view", description: "Reset the view (top, whole volume)" },
  { keys: ["1"], command: "view-top", description: "Standard view: top" },
  { keys: ["2"], command: "view-bottom", description: "Standard view: bottom" },
  { keys: ["3"], command: "view-front", description: "Standard view: front" },
  { keys: ["4"], command: "view-back", description: "Standard view: back" },
  { keys: ["5"], command: "view-left", description: "Standard view: left" },
  { keys: ["6"], command: "view-right", description: "Standard view: right" },
  { keys: ["ArrowLeft"], command: "orbit-left", description: "Orbit left" },
  { keys: ["ArrowRight"], command: "orbit-right", description: "Orbit right" },
  { keys: ["ArrowUp"], command: "orbit-up", description: "Orbit up" },
  { keys: ["ArrowDown"], command: "orbit-down", description: "Orbit down" },
  { keys: ["+", "="], command: "zoom-in", description: "Zoom in" },
  { keys: ["-", "_"], command: "zoom-out", description: "Zoom out" },
  { keys: ["]"], command: "next-channel", description: "Select the next channel" },
  { keys: ["["], command: "previous-channel", description: "Select the previous channel" },
  { keys: ["v"], command: "toggle-channel", description: "Show or hide the selected channel" },
  { keys: ["s"], command: "save-image", description: "Save the image as a lossless PNG (size in Export)" },
  { keys: ["l"], command: "copy-link", description: "Copy the session link" },
  { keys: ["x"], command: "export-movie", description: "Export a movie (settings in Export)" },
  { keys: ["c"], command: "cancel-job", description: "Cancel the newest running job" },
  { keys: ["i"], command: "toggle-probe", description: "Value probe on/off (hover the view)" },
  { keys: ["h"], command: "histogram-log", description: "Histogram: log / linear scale" },
];

export interface KeyInput {
  key: string;
  ctrlKey: boolean;
  metaKey: boolean;
  altKey: boolean;
  targetIsEditable: boolean; // focus in a text/number field or slider: keys belong to it
}

const kArrowKeys = new Set(["ArrowLeft", "ArrowRight", "ArrowUp", "ArrowDown"]);

export function commandForKey(input: KeyInput): Command | null {
  // Browser and OS shortcuts (Ctrl+R, Cmd+C, …) stay theirs.
  if (input.ctrlKey || input.metaKey || input.altKey) return null;
  if (input.targetIsEditable) return null;
  const key = kArrowKeys.has(input.key) || input.key.length !== 1 ? input.key : input.key.toLowerCase();
  for (const shortcut of kShortcuts) {
    if (shortcut.keys.includes(key)) return shortcut.command;
  }
  return null;
}
