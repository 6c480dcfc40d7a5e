import { describe, expect, it } from "vitest";
import { commandForKey, kShortcuts, type KeyInput } from "./keyboard";
import { brushCommandForKey } from "./ui/brush";

const plain: Omit<KeyInput, "key"> = { ctrlKey: false, metaKey: false, altKey: false, targetIsEditable: false };

describe("keyboard shortcuts", () => {
  it("maps keys to commands, case-insensitively for letters", () => {
    expect(commandForKey({ ...plain, key: "m" })).toBe("toggle-mode");
    expect(commandForKey({ ...plain, key: "M" })).toBe("toggle-mode");
    expect(commandForKey({ ...plain, key: "3" })).toBe("view-front");
    expect(commandForKey({ ...plain, key: "ArrowLeft" })).toBe("orbit-left");
    expect(commandForKey({ ...plain, key: "?" })).toBe("help");
    expect(commandForKey({ ...plain, key: "q" })).toBeNull();
  });

  it("leaves modified keys and keys typed into fields alone", () => {
    expect(commandForKey({ ...plain, key: "r", ctrlKey: true })).toBeNull();
    expect(commandForKey({ ...plain, key: "s", metaKey: true })).toBeNull();
    expect(commandForKey({ ...plain, key: "m", targetIsEditable: true })).toBeNull();
  });

  it("leaves the brush keys to the brush (it sees keys first, painting or not)", () => {
    for (const s of kShortcuts) {
      for (const key of s.keys) {
        const brush = brushCommandForKey({ ...plain, key, shiftKey: false }, false);
        expect(brush, `${key} (${s.command}) is also a brush key`).toBeNull();
      }
    }
  });

  it("binds every key to exactly one command", () => {
    const seen = new Map<string, string>();
    for (const s of kShortcuts) {
      for (const key of s.keys) {
        expect(seen.has(key), `key ${key} bound twice`).toBe(false);
        seen.set(key, s.command);
      }
    }
  });
});
