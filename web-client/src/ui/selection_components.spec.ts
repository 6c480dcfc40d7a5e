import { describe, expect, it } from "vitest";
import { pb } from "../protocol";
import { labelSetFromProto, LabelModel } from "./labels_model";
import { componentsSummary, runSelectionComponentsMessage, thresholdSummary } from "./selection_components";

describe("components of the selection", () => {
  it("builds RunSelectionComponents for a channel of the dataset with the chosen connectivity", () => {
    expect(runSelectionComponentsMessage(1, 2, "6")).toEqual({ ok: true, message: { channelIndex: 1, sixConnected: true } });
    expect(runSelectionComponentsMessage(0, 1, "26")).toEqual({ ok: true, message: { channelIndex: 0, sixConnected: false } });
    // The message encodes with field 46 of ClientMessage.
    const bytes = pb.ClientMessage.encode({ seq: 3, runSelectionComponents: { channelIndex: 1, sixConnected: true } }).finish();
    const back = pb.ClientMessage.decode(bytes);
    expect(back.msg).toBe("runSelectionComponents");
    expect(back.runSelectionComponents?.channelIndex).toBe(1);
    expect(back.runSelectionComponents?.sixConnected).toBe(true);
  });

  it("refuses channels outside the dataset", () => {
    for (const [channel, count] of [[2, 2], [-1, 2], [0, 0], [0.5, 2]] as const) {
      const checked = runSelectionComponentsMessage(channel, count, "26");
      expect(checked.ok).toBe(false);
      if (!checked.ok) expect(checked.error).toMatch(/channel/);
    }
  });

  it("shows a components set like a Brainbow set: its kind, rows and summary", () => {
    const state: pb.ILabelState = {
      labelSetId: 7,
      kind: pb.LabelSetKind.LABEL_SET_KIND_SELECTION_COMPONENTS,
      channelIndex: 1,
      componentCount: 2,
      showLabels: true,
    };
    expect(labelSetFromProto(state)?.kind).toBe("selection-components");
    const m = new LabelModel();
    m.applyLabelState(state);
    m.applyComponentList({ labelSetId: 7, offset: 0, totalComponents: 2, components: [{ id: 1, voxels: 40 }, { id: 2, voxels: 3 }] });
    expect(m.state.rows.map((r) => r.voxels)).toEqual([40, 3]);
    expect(componentsSummary(2, 1, "6")).toBe("2 components of the selection (channel 2, 6-connected)");
    expect(componentsSummary(1, 0, null)).toBe("1 component of the selection (channel 1)");
  });

  it("names a threshold-components set honestly and a tiled Brainbow set as Brainbow", () => {
    expect(labelSetFromProto({ labelSetId: 2, kind: pb.LabelSetKind.LABEL_SET_KIND_THRESHOLD_COMPONENTS })?.kind).toBe("threshold-components");
    expect(labelSetFromProto({ labelSetId: 3, kind: pb.LabelSetKind.LABEL_SET_KIND_THRESHOLD_TRACKING })?.kind).toBe("threshold-tracking");
    expect(thresholdSummary(3, 0)).toMatch(/^3 components of channel 1 above the threshold .*without Brainbow's ID merging/);
    expect(thresholdSummary(3, 0)).not.toMatch(/streamed/);
    // Brainbow on a streamed channel (labelled in tiles) is a Brainbow set.
    expect(labelSetFromProto({ labelSetId: 3, kind: pb.LabelSetKind.LABEL_SET_KIND_BRAINBOW })?.kind).toBe("brainbow");
  });
});
