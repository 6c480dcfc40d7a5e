import { describe, expect, it } from "vitest";
import { channelFromProto, channelToProto, defaultChannelParams, pb, type ChannelParams } from "../protocol";
import { kChannelSliders } from "./panels";

describe("channel property sliders (SPEC §2)", () => {
  it("cover every numeric transfer-function parameter, boundary high/max and saturation included", () => {
    const numeric = (Object.keys(defaultChannelParams()) as (keyof ChannelParams)[]).filter(
      (k) => typeof defaultChannelParams()[k] === "number",
    );
    expect(kChannelSliders.map((s) => s.key).sort()).toEqual([...numeric].sort());
    for (const key of ["boundaryLow", "boundaryHigh", "boundaryMax", "offsetLow", "offsetHigh"] as const) {
      expect(kChannelSliders.some((s) => s.key === key)).toBe(true);
    }
    expect(new Set(kChannelSliders.map((s) => s.label)).size).toBe(kChannelSliders.length);
  });

  it("start at the SPEC defaults within their ranges", () => {
    const d = defaultChannelParams();
    for (const s of kChannelSliders) {
      expect(d[s.key], s.key).toBeGreaterThanOrEqual(s.min);
      expect(d[s.key], s.key).toBeLessThanOrEqual(s.max);
      expect(s.step).toBeGreaterThan(0);
    }
  });

  it("send boundary high and boundary max in SetChannelParams", () => {
    const edited: ChannelParams = { ...defaultChannelParams(), boundaryHigh: 0.2, boundaryMax: 0.8, offsetHigh: 0.6 };
    const bytes = pb.ClientMessage.encode({ seq: 9, setChannelParams: { channelIndex: 1, params: channelToProto(edited) } }).finish();
    const back = channelFromProto(pb.ClientMessage.decode(bytes).setChannelParams?.params);
    expect(back.boundaryHigh).toBeCloseTo(0.2, 6);
    expect(back.boundaryMax).toBeCloseTo(0.8, 6);
    expect(back.offsetHigh).toBeCloseTo(0.6, 6);
  });
});
