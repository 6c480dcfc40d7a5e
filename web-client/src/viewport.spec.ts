import { describe, expect, it } from "vitest";
import { deviceViewport, sameSize } from "./viewport";

describe("deviceViewport", () => {
  it("multiplies by devicePixelRatio", () => {
    expect(deviceViewport(640, 480, 1.5)).toEqual({ width: 960, height: 720 });
  });

  it("caps the ratio at 2", () => {
    expect(deviceViewport(400, 300, 3)).toEqual({ width: 800, height: 600 });
  });

  it("caps each side at 4096 and keeps the aspect ratio", () => {
    const size = deviceViewport(3840, 1080, 2);
    expect(size.width).toBe(4096);
    expect(size.height).toBe(1152);
  });

  it("never returns zero or NaN", () => {
    expect(deviceViewport(0, 0, 1)).toEqual({ width: 1, height: 1 });
    expect(deviceViewport(Number.NaN, 10, Number.NaN)).toEqual({ width: 1, height: 10 });
    expect(deviceViewport(100, 100, 0)).toEqual({ width: 100, height: 100 });
  });

  it("compares sizes", () => {
    expect(sameSize(null, { width: 1, height: 1 })).toBe(false);
    expect(sameSize({ width: 2, height: 3 }, { width: 2, height: 3 })).toBe(true);
  });
});
