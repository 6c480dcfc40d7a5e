import { describe, expect, it } from "vitest";
import { pb } from "../protocol";
import { cameraOnComponent, LabelModel, runBrainbowMessage, runTrackingMessage, sortRows, type ComponentRow } from "./labels_model";
import { defaultCamera } from "../camera";

function row(id: number, voxels: number, mean = 0): ComponentRow {
  return {
    id,
    voxels,
    volumeUm3: voxels * 0.5,
    centroidUm: { x: id, y: 0, z: 0 },
    bboxMin: { x: 0, y: 0, z: 0 },
    bboxMax: { x: 1, y: 1, z: 1 },
    meanIntensity: mean,
    minIntensity: 0,
    maxIntensity: 0,
    color: { r: 1, g: 0, b: 0 },
  };
}

describe("label model", () => {
  it("keeps rows of the current label set only and pages them in order", () => {
    const m = new LabelModel();
    expect(m.applyComponentList({ labelSetId: 3, components: [{ id: 1, voxels: 5 }] })).toBe(false);
    m.applyLabelState({ labelSetId: 3, componentCount: 3, showLabels: true, render: pb.LabelRender.LABEL_RENDER_MIP_SHADED });
    expect(m.state.labelSet?.render).toBe("mip-shaded");
    m.applyComponentList({ labelSetId: 3, offset: 0, totalComponents: 3, components: [{ id: 1, voxels: 9 }, { id: 2, voxels: 7 }] });
    expect(m.nextPageOffset()).toBe(2);
    m.applyComponentList({ labelSetId: 3, offset: 2, totalComponents: 3, components: [{ id: 3, voxels: 1 }] });
    expect(m.state.rows.map((r) => r.id)).toEqual([1, 2, 3]);
    expect(m.nextPageOffset()).toBeNull();
    // A stale page of an older set is ignored; a new set clears the rows.
    expect(m.applyComponentList({ labelSetId: 2, components: [{ id: 9 }] })).toBe(false);
    m.applyLabelState({ labelSetId: 4, componentCount: 1 });
    expect(m.state.rows).toEqual([]);
    m.applyLabelState({ labelSetId: 0 });
    expect(m.state.labelSet).toBeNull();
  });

  it("a highlight change keeps the rows", () => {
    const m = new LabelModel();
    m.applyLabelState({ labelSetId: 5, componentCount: 1 });
    m.applyComponentList({ labelSetId: 5, totalComponents: 1, components: [{ id: 1, voxels: 2 }] });
    m.applyLabelState({ labelSetId: 5, componentCount: 1, highlightedComponent: 1 });
    expect(m.state.rows.length).toBe(1);
    expect(m.state.labelSet?.highlighted).toBe(1);
  });

  it("sorts by size, id, volume or intensity with ties by id", () => {
    const rows = [row(3, 10, 5), row(1, 30, 1), row(2, 10, 9)];
    expect(sortRows(rows, "voxels", true).map((r) => r.id)).toEqual([1, 2, 3]);
    expect(sortRows(rows, "voxels", false).map((r) => r.id)).toEqual([2, 3, 1]);
    expect(sortRows(rows, "id", false).map((r) => r.id)).toEqual([1, 2, 3]);
    expect(sortRows(rows, "mean", true).map((r) => r.id)).toEqual([2, 3, 1]);
    expect(rows.map((r) => r.id)).toEqual([3, 1, 2]); // input untouched
  });

  it("validates the run forms", () => {
    const form = { channel: 1, timepoint: 0, seed: 7, threshold: 0.2, preset: "cells" as const };
    const ok = runBrainbowMessage(form);
    expect(ok.ok && ok.message.params?.preset).toBe(pb.LabelPreset.LABEL_PRESET_CELLS);
    expect(runBrainbowMessage({ ...form, seed: -1 }).ok).toBe(false);
    expect(runBrainbowMessage({ ...form, seed: 1.5 }).ok).toBe(false);
    expect(runBrainbowMessage({ ...form, threshold: 2 }).ok).toBe(false);
    expect(runBrainbowMessage({ ...form, threshold: Number.NaN }).ok).toBe(false);
    const tracking = { ...form, preset: "tracking" as const, firstTimepoint: 0, lastTimepoint: 3 };
    const t = runTrackingMessage(tracking, 4);
    expect(t.ok && t.message.lastTimepoint).toBe(3);
    expect(runTrackingMessage(tracking, 1).ok).toBe(false);
    expect(runTrackingMessage({ ...tracking, lastTimepoint: 4 }, 4).ok).toBe(false);
    expect(runTrackingMessage({ ...tracking, firstTimepoint: 3 }, 4).ok).toBe(false);
  });

  it("centres the camera on a centroid in box coordinates", () => {
    const camera = { ...defaultCamera(), distance: 42 };
    const moved = cameraOnComponent(camera, { x: 10, y: 5, z: 2 }, { x: 20, y: 20, z: 4 });
    expect(moved.target).toEqual({ x: 0, y: -5, z: 0 });
    expect(moved.distance).toBe(42);
    expect(moved.orientation).toEqual(camera.orientation);
    expect(moved.orientation).not.toBe(camera.orientation);
  });
});
