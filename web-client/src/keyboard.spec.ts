import { describe, expect, it } from "vitest";
import { commandForKey, kShortcuts, type KeyInput } from "./keyboard";

const plain: Omit<KeyInput, "key"> = { ctrlKey: false, metaKey: false, altKey: false, targetIsEditable: false };

describe("keyboard shortcuts", () => {
  it("maps keys to commands, case-insensitively for letters", () => {
    expect(commandForKey({ ...plain, key: "m" })).toBe("toggle-mode");
    expect(commandForKey({ ...plain, key: "M" })).toBe("toggle-mode");
    expect(commandForKey({ ...plain, key: "3" })).toBe("view-front");
    expect(commandForKey({ ...plain, key: "ArrowLeft" })).toBe("orbit-left");
    expect(commandForKey({ ...plain, key: "?" })).toBe("help");
    expect(commandForKey({ ...plain, key: "x" })).toBeNull();
  });

  it("leaves modified keys and keys typed into fields alone", () => {
    expect(commandForKey({ ...plain, key: "r", ctrlKey: true })).toBeNull();
    expect(commandForKey({ ...plain, key: "s", metaKey: true })).toBeNull();
    expect(commandForKey({ ...plain, key: "m", targetIsEditable: true })).toBeNull();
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
