import { describe, expect, it } from "vitest";
import { chooseScaleBar, formatMicrons } from "./scale_bar";

describe("scale bar", () => {
  it("picks 1-2-5 lengths no wider than the target", () => {
    expect(chooseScaleBar(0.1, 120)).toEqual({ lengthUm: 10, widthPx: 100, label: "10 µm" });
    expect(chooseScaleBar(0.25, 120)?.lengthUm).toBe(20);
    expect(chooseScaleBar(1, 120)?.lengthUm).toBe(100);
    expect(chooseScaleBar(0.05, 120)?.lengthUm).toBe(5);
    const bar = chooseScaleBar(0.0123, 100);
    expect(bar?.widthPx).toBeLessThanOrEqual(100);
    expect(bar?.widthPx).toBeGreaterThan(40);
  });

  it("refuses meaningless scales", () => {
    expect(chooseScaleBar(0)).toBeNull();
    expect(chooseScaleBar(Number.NaN)).toBeNull();
    expect(chooseScaleBar(-1)).toBeNull();
  });

  it("formats units", () => {
    expect(formatMicrons(0.5)).toBe("500 nm");
    expect(formatMicrons(2000)).toBe("2 mm");
    expect(formatMicrons(50)).toBe("50 µm");
  });
});
