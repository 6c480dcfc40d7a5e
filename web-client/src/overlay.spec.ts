import { describe, expect, it } from "vitest";
import { tierLine } from "./overlay";

describe("stats overlay", () => {
  it("shows the pyramid level of coarse frames, nothing extra at full resolution", () => {
    expect(tierLine({ tier: "still", width: 640, height: 480, resolutionLevel: 0 })).toBe("still  640×480");
    expect(tierLine({ tier: "still", width: 640, height: 480 })).toBe("still  640×480");
    expect(tierLine({ tier: "interactive", width: 320, height: 240, resolutionLevel: 2 })).toBe("interactive  320×240  level 2 (1/4)");
  });
});
