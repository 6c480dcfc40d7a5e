import { describe, expect, it, vi } from "vitest";
import { LatestPerKey, debounce } from "./outbound";

describe("LatestPerKey", () => {
  it("delivers only the newest value per key, once per scheduled frame", () => {
    const frames: (() => void)[] = [];
    const delivered: [string, number][] = [];
    const q = new LatestPerKey<number>((run) => frames.push(run), (k, v) => delivered.push([k, v]));
    q.put("camera", 1);
    q.put("camera", 2);
    q.put("channel:0", 7);
    q.put("camera", 3);
    expect(frames).toHaveLength(1);
    expect(q.size).toBe(2);
    frames[0]?.();
    expect(delivered).toEqual([
      ["channel:0", 7],
      ["camera", 3],
    ]);
    q.put("camera", 4);
    expect(frames).toHaveLength(2);
    q.clear();
    frames[1]?.();
    expect(delivered).toHaveLength(2);
  });
});

describe("debounce", () => {
  it("runs once after the calls stop", () => {
    vi.useFakeTimers();
    const run = vi.fn();
    const d = debounce(run, 100);
    d();
    vi.advanceTimersByTime(50);
    d();
    vi.advanceTimersByTime(99);
    expect(run).not.toHaveBeenCalled();
    vi.advanceTimersByTime(1);
    expect(run).toHaveBeenCalledTimes(1);
    vi.useRealTimers();
  });
});
