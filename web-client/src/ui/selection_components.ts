// "Components of the selection" (issue #9 p5): runs RunSelectionComponents on the selected
// channel's paint selection with a chosen connectivity. The result is the session's label set, so
// the Labels panel shows its table, highlight and CSV like a Brainbow set; on a channel streamed
// from disk the server analyses the selection brick by brick. Pure message logic plus one small
// control; the Labels panel places the control and disables it while a label job runs.
import { el, radioGroup } from "./controls";
import type { pb } from "../protocol";

export type Connectivity = "26" | "6";

export type ComponentsCheck = { ok: true; message: pb.IRunSelectionComponents } | { ok: false; error: string };

export function runSelectionComponentsMessage(channel: number, channelCount: number, connectivity: Connectivity): ComponentsCheck {
  if (!Number.isInteger(channel) || channel < 0 || channel >= channelCount) {
    return { ok: false, error: "pick a channel of the dataset first" };
  }
  return { ok: true, message: { channelIndex: channel, sixConnected: connectivity === "6" } };
}

// Status line of a finished components set.
export function componentsSummary(count: number, channel: number, connectivity: Connectivity | null): string {
  const connected = connectivity === null ? "" : `, ${connectivity}-connected`;
  return `${count} component${count === 1 ? "" : "s"} of the selection (channel ${channel + 1}${connected})`;
}

// A set of kind THRESHOLD_COMPONENTS: the components of a channel's foreground (no ID merging
// passes). RunBrainbow no longer answers with it: on a channel streamed from disk the server runs
// Brainbow tile by tile and the set is a Brainbow set.
export function thresholdSummary(count: number, channel: number): string {
  return `${count} component${count === 1 ? "" : "s"} of channel ${channel + 1} above the threshold ` +
    "(components of the foreground, without Brainbow's ID merging)";
}

export interface SelectionComponentsActions {
  run(message: pb.IRunSelectionComponents): void;
  showError(message: string): void;
}

export class SelectionComponentsControl {
  readonly element: HTMLElement;
  private readonly button = el("button", { type: "button", "data-control": "labels-components" }, ["Components of selection"]);
  private readonly connectivity;
  private chosen: Connectivity = "26";
  private channel = 0;
  private channelCount = 0;
  // The connectivity of the last run from this client (the server's LabelState does not carry it).
  lastRun: Connectivity | null = null;

  constructor(private readonly actions: SelectionComponentsActions) {
    this.connectivity = radioGroup<Connectivity>("Connectivity", "labels-connectivity", [
      { value: "26", label: "26 (faces, edges, corners)" },
      { value: "6", label: "6 (faces)" },
    ], (value) => {
      this.chosen = value;
    });
    this.connectivity.set("26");
    this.button.addEventListener("click", () => this.run());
    this.element = el("div", { class: "selection-components", "data-info": "selection-components" }, [
      this.connectivity.element,
      el("div", { class: "button-row" }, [this.button]),
    ]);
  }

  update(channel: number, channelCount: number, enabled: boolean): void {
    this.channel = channel;
    this.channelCount = channelCount;
    this.button.disabled = !enabled || channelCount === 0;
  }

  private run(): void {
    const connectivity = this.chosen;
    const checked = runSelectionComponentsMessage(this.channel, this.channelCount, connectivity);
    if (!checked.ok) return this.actions.showError(checked.error);
    this.lastRun = connectivity;
    this.actions.run(checked.message);
  }
}
