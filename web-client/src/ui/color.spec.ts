import { describe, expect, it } from "vitest";
import { hexToRgb, rgbToHex } from "./color";

describe("colour conversion", () => {
  it("round-trips hex", () => {
    expect(rgbToHex({ r: 1, g: 0, b: 0.5 })).toBe("#ff0080");
    const back = hexToRgb("#ff0080");
    expect(back?.r).toBe(1);
    expect(back?.b).toBeCloseTo(128 / 255);
  });

  it("clamps out-of-range floats and rejects bad hex", () => {
    expect(rgbToHex({ r: 2, g: -1, b: Number.NaN })).toBe("#ff0000");
    expect(hexToRgb("red")).toBeNull();
    expect(hexToRgb("#12345")).toBeNull();
  });
});
