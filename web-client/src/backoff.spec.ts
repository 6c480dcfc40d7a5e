import { describe, expect, it } from "vitest";
import { reconnectDelayMs } from "./backoff";

describe("reconnectDelayMs", () => {
  it("grows exponentially up to the cap", () => {
    expect(reconnectDelayMs(0, 1)).toBe(500);
    expect(reconnectDelayMs(1, 1)).toBe(1000);
    expect(reconnectDelayMs(3, 1)).toBe(4000);
    expect(reconnectDelayMs(10, 1)).toBe(10_000);
    expect(reconnectDelayMs(1e6, 1)).toBe(10_000);
  });

  it("jitters between half and all of the ceiling", () => {
    expect(reconnectDelayMs(2, 0)).toBe(1000);
    expect(reconnectDelayMs(2, 0.5)).toBe(1500);
    expect(reconnectDelayMs(-5, -1)).toBe(250);
  });
});
