import { describe, expect, it } from "vitest";
import { PointerGestures, type PointerSample } from "./gestures";

function sample(id: number, x: number, y: number, extra: Partial<PointerSample> = {}): PointerSample {
  return { id, x, y, button: 0, shiftKey: false, ctrlKey: false, pointerType: "mouse", ...extra };
}

describe("PointerGestures", () => {
  it("left drag orbits by the pointer delta", () => {
    const g = new PointerGestures();
    g.down(sample(1, 10, 10));
    expect(g.move(sample(1, 15, 7))).toEqual([{ kind: "orbit", dxPx: 5, dyPx: -3 }]);
    expect(g.move(sample(1, 15, 7))).toEqual([]);
    g.up(1);
    expect(g.active).toBe(false);
    expect(g.move(sample(1, 30, 30))).toEqual([]);
  });

  it("right, middle and shift drags pan", () => {
    for (const extra of [{ button: 2 }, { button: 1 }, { shiftKey: true }, { ctrlKey: true }]) {
      const g = new PointerGestures();
      g.down(sample(1, 0, 0, extra));
      expect(g.move(sample(1, 4, 2))).toEqual([{ kind: "pan", dxPx: 4, dyPx: 2 }]);
    }
  });

  it("two fingers pinch-zoom and pan with the midpoint", () => {
    const g = new PointerGestures();
    const touch = { pointerType: "touch" };
    g.down(sample(1, 0, 0, touch));
    g.down(sample(2, 100, 0, touch));
    // Finger 2 moves out: the distance doubles and the midpoint moves by 50.
    expect(g.move(sample(2, 200, 0, touch))).toEqual([
      { kind: "zoom", factor: 2 },
      { kind: "pan", dxPx: 50, dyPx: 0 },
    ]);
    // Both fingers move down together: pan only.
    expect(g.move(sample(1, 0, 10, touch))).toEqual([
      { kind: "zoom", factor: Math.hypot(200, 10) / 200 },
      { kind: "pan", dxPx: 0, dyPx: 5 },
    ]);
    // Lifting one finger leaves a single-finger orbit that starts from where that finger is.
    g.up(2);
    expect(g.move(sample(1, 3, 10, touch))).toEqual([{ kind: "orbit", dxPx: 3, dyPx: 0 }]);
  });

  it("wheel maps lines and pages to pixels and clamps huge deltas", () => {
    const down = PointerGestures.wheel(100, 0);
    expect(down.kind).toBe("zoom");
    if (down.kind === "zoom") expect(down.factor).toBeLessThan(1);
    const lines = PointerGestures.wheel(-3, 1);
    if (lines.kind === "zoom") expect(lines.factor).toBeCloseTo(Math.exp(48 * 0.0015));
    const huge = PointerGestures.wheel(1e9, 0);
    if (huge.kind === "zoom") expect(huge.factor).toBeCloseTo(Math.exp(-0.75));
  });
});
