import { describe, expect, it } from "vitest";
import { FrameRateMeter, InputLatencyMeter } from "./stats";

describe("FrameRateMeter", () => {
  it("counts frames in the last second", () => {
    const m = new FrameRateMeter(1000);
    for (let t = 0; t < 1000; t += 50) m.record(t, 20_000);
    expect(m.framesPerSecond(999)).toBe(20);
    expect(m.kilobytesPerFrame(999)).toBeCloseTo(20);
    expect(m.kilobitsPerSecond(999)).toBeCloseTo(20 * 8 * 20);
    // Half a second later only the newer half is in the window.
    expect(m.framesPerSecond(1499)).toBe(10);
    expect(m.framesPerSecond(5000)).toBe(0);
    expect(m.kilobytesPerFrame(5000)).toBe(0);
  });

  it("stays bounded when frames arrive faster than its capacity", () => {
    const m = new FrameRateMeter(1000, 8);
    for (let i = 0; i < 100; ++i) m.record(i, 1000);
    expect(m.framesPerSecond(100)).toBe(8);
  });
});

describe("InputLatencyMeter", () => {
  it("measures from the newest input reflected in the frame", () => {
    const m = new InputLatencyMeter();
    m.recordInput(1, 100);
    m.recordInput(2, 110);
    m.recordInput(5, 130);
    expect(m.onFrame(2, 150)).toBe(40);
    // Input 2 is used up; the refinement frame of the same input measures nothing.
    expect(m.onFrame(2, 400)).toBeNull();
    // A frame echoing a non-input seq (e.g. an ack) counts for the newest input before it.
    expect(m.onFrame(7, 160)).toBe(30);
    expect(m.medianMs()).toBe(35);
  });

  it("ignores frames older than every input and reports null before any measurement", () => {
    const m = new InputLatencyMeter();
    expect(m.medianMs()).toBeNull();
    m.recordInput(10, 0);
    expect(m.onFrame(3, 5)).toBeNull();
    expect(m.onFrame(0, 5)).toBeNull();
  });

  it("keeps a median of recent values", () => {
    const m = new InputLatencyMeter(16, 3);
    const latencies = [10, 1000, 20, 30];
    latencies.forEach((latency, i) => {
      m.recordInput(i + 1, 0);
      m.onFrame(i + 1, latency);
    });
    expect(m.medianMs()).toBe(30); // of 1000, 20, 30
  });
});
