// The Labels panel (issue #8): run Synthetic Brainbow or tracking, show or hide the labels, MIP +
// shading, the component list (sortable; a click highlights the component and centres the camera
// on it) and CSV downloads. State comes from LabelModel; every control calls an action.
import type { DatasetInfo } from "../protocol";
import { checkbox, el, radioGroup, section, type CheckControl } from "./controls";
import {
  kComponentPage,
  runBrainbowMessage,
  runTrackingMessage,
  sortRows,
  type ComponentRow,
  type LabelModelState,
  type LabelPresetName,
  type LabelRenderName,
  type SortKey,
} from "./labels_model";
import type { pb } from "../protocol";
import { componentsSummary, SelectionComponentsControl, thresholdSummary } from "./selection_components";

export interface LabelActions {
  runBrainbow(message: pb.IRunBrainbow): void;
  runTracking(message: pb.IRunTracking): void;
  runSelectionComponents(message: pb.IRunSelectionComponents): void;
  cancelJob(jobId: number): void;
  setDisplay(labelSetId: number, showLabels: boolean, render: LabelRenderName): void;
  highlight(labelSetId: number, row: ComponentRow | null): void;
  requestPage(labelSetId: number, offset: number): void;
  downloadCsv(labelSetId: number, kind: "components" | "tracks" | "track-events"): void;
  showError(message: string): void;
}

export interface LabelContext {
  dataset: DatasetInfo | null;
  timepoint: number;
  selectedChannel: number;
  canEdit: boolean;
  channelCount: number;
}

function numberInput(name: string, label: string, value: string, attrs: Record<string, string> = {}) {
  const id = `labels-${name}`;
  const input = el("input", { type: "number", id, value, "data-control": `labels-${name}`, ...attrs });
  return { input, element: el("div", { class: "slider" }, [el("label", { for: id }, [label]), input]) };
}

function rgbCss(c: { r: number; g: number; b: number }): string {
  const b = (v: number) => Math.round(Math.min(Math.max(v, 0), 1) * 255);
  return `rgb(${b(c.r)}, ${b(c.g)}, ${b(c.b)})`;
}

export class LabelsPanel {
  readonly element: HTMLElement;
  private readonly seed = numberInput("seed", "Seed", "1", { min: "0", step: "1" });
  private readonly threshold = numberInput("threshold", "Threshold", "0.1", { min: "0", max: "1", step: "0.01" });
  private readonly first = numberInput("first", "First time point", "0", { min: "0", step: "1" });
  private readonly last = numberInput("last", "Last time point", "0", { min: "0", step: "1" });
  private readonly preset = el("select", { id: "labels-preset", "data-control": "labels-preset" }, [
    el("option", { value: "thesis" }, ["Brainbow (thesis Fig. 5.7)"]),
    el("option", { value: "cells" }, ["Cells (thesis Fig. 5.14)"]),
    el("option", { value: "tracking" }, ["Whole cells (tracking default)"]),
  ]);
  private readonly runButton = el("button", { type: "button", "data-control": "labels-run" }, ["Run Brainbow"]);
  private readonly trackButton = el("button", { type: "button", "data-control": "labels-track" }, ["Run tracking"]);
  private readonly cancelButton = el("button", { type: "button", "data-control": "labels-cancel", hidden: "" }, ["Cancel"]);
  private readonly progress = el("progress", { max: "1", value: "0", "data-info": "labels-progress", hidden: "" });
  private readonly status = el("div", { class: "muted", "data-info": "labels-status", role: "status" }, ["No labels yet"]);
  private readonly show: CheckControl;
  private readonly render;
  private readonly table = el("table", { class: "component-table", "data-info": "components" });
  private readonly tbody = el("tbody");
  private readonly more = el("button", { type: "button", "data-control": "labels-more", hidden: "" }, ["More rows"]);
  private readonly csvComponents = el("button", { type: "button", "data-control": "labels-csv-components", disabled: "" }, ["Components CSV"]);
  private readonly csvTracks = el("button", { type: "button", "data-control": "labels-csv-tracks", disabled: "" }, ["Tracks CSV"]);
  private readonly tracksInfo = el("div", { class: "muted", "data-info": "tracks" });
  private sortKey: SortKey = "voxels";
  private descending = true;
  private state: Readonly<LabelModelState> | null = null;
  private context: LabelContext = { dataset: null, timepoint: 0, selectedChannel: 0, canEdit: false, channelCount: 0 };
  private readonly components: SelectionComponentsControl;

  constructor(private readonly actions: LabelActions) {
    this.components = new SelectionComponentsControl({
      run: (m) => actions.runSelectionComponents(m),
      showError: (m) => actions.showError(m),
    });
    this.show = checkbox("Show labels", "labels-show", (v) => this.sendDisplay(v, this.currentRender()));
    this.render = radioGroup<LabelRenderName>("Label rendering", "labels-render", [
      { value: "dvr", label: "Volume" },
      { value: "mip-shaded", label: "MIP + shading" },
    ], (r) => this.sendDisplay(this.state?.labelSet?.showLabels ?? true, r));
    this.runButton.addEventListener("click", () => this.run(false));
    this.trackButton.addEventListener("click", () => this.run(true));
    this.cancelButton.addEventListener("click", () => {
      const job = this.state?.job;
      if (job?.running) this.actions.cancelJob(job.id);
    });
    this.more.addEventListener("click", () => {
      const set = this.state?.labelSet;
      if (set) this.actions.requestPage(set.id, this.state?.rows.length ?? 0);
    });
    this.csvComponents.addEventListener("click", () => this.csv("components"));
    this.csvTracks.addEventListener("click", () => this.csv("tracks"));
    const header = el("tr");
    const columns: { key: SortKey | null; label: string }[] = [
      { key: null, label: "" },
      { key: "id", label: "ID" },
      { key: "voxels", label: "Voxels" },
      { key: "volume", label: "µm³" },
      { key: "mean", label: "Mean" },
    ];
    for (const c of columns) {
      const th = el("th", { scope: "col" });
      if (c.key === null) {
        th.append(el("span", { class: "sr-only" }, ["Colour"]));
      } else {
        const key = c.key;
        const b = el("button", { type: "button", class: "sort", "data-control": `labels-sort-${key}` }, [c.label]);
        b.addEventListener("click", () => {
          this.descending = this.sortKey === key ? !this.descending : key !== "id";
          this.sortKey = key;
          this.renderRows();
        });
        th.append(b);
      }
      header.append(th);
    }
    this.table.append(el("thead", {}, [header]), this.tbody);
    const presetId = "labels-preset";
    this.element = section("Labels (Brainbow, tracking, components)", "labels", [
      el("div", { class: "slider" }, [el("label", { for: presetId }, ["Preset"]), this.preset]),
      this.seed.element,
      this.threshold.element,
      el("div", { class: "button-row" }, [this.runButton]),
      this.first.element,
      this.last.element,
      el("div", { class: "button-row" }, [this.trackButton, this.cancelButton]),
      this.components.element,
      this.progress,
      this.status,
      this.show.element,
      this.render.element,
      this.tracksInfo,
      el("div", { class: "component-scroll" }, [this.table]),
      el("div", { class: "button-row" }, [this.more, this.csvComponents, this.csvTracks]),
    ]);
  }

  update(state: Readonly<LabelModelState>, context: LabelContext): void {
    const datasetChanged = context.dataset !== this.context.dataset;
    this.state = state;
    this.context = context;
    const timepoints = context.dataset?.timepointCount ?? 1;
    if (datasetChanged) {
      this.last.input.value = String(Math.max(timepoints - 1, 0));
      this.first.input.max = this.last.input.max = String(Math.max(timepoints - 1, 0));
    }
    const running = state.job?.running ?? false;
    this.runButton.disabled = running || !context.canEdit || context.dataset === null;
    this.trackButton.disabled = running || !context.canEdit || timepoints < 2;
    this.components.update(context.selectedChannel, context.channelCount, !running && context.canEdit);
    this.cancelButton.hidden = !running;
    this.cancelButton.disabled = !context.canEdit;
    this.progress.hidden = !running;
    if (state.job) this.progress.value = state.job.fraction;
    const set = state.labelSet;
    if (running && state.job) {
      this.status.textContent = `${state.job.kind}: ${Math.round(state.job.fraction * 100)} %${state.job.message ? ` — ${state.job.message}` : ""}`;
    } else if (set !== null && set.kind === "selection-components") {
      this.status.textContent = componentsSummary(set.componentCount, set.channel, this.components.lastRun);
    } else if (set !== null && set.kind === "threshold-components") {
      this.status.textContent = thresholdSummary(set.componentCount, set.channel);
    } else if (set !== null) {
      const what = set.kind === "tracking"
        ? `tracking t ${set.firstTimepoint}–${set.lastTimepoint}`
        : set.kind === "threshold-tracking"
          ? `tracking of thresholded components (no Brainbow) t ${set.firstTimepoint}–${set.lastTimepoint}`
          : "Brainbow";
      this.status.textContent = `${set.componentCount} components (${what}, channel ${set.channel + 1}, t ${set.displayedTimepoint})`;
    } else if (state.job && !state.job.running && state.job.message) {
      this.status.textContent = state.job.message;
    }
    this.show.set(set?.showLabels ?? false);
    this.render.set(set?.render ?? "dvr");
    this.csvComponents.disabled = set === null;
    this.csvTracks.disabled = set === null || (set.kind !== "tracking" && set.kind !== "threshold-tracking");
    const t = state.tracks;
    this.tracksInfo.textContent = t !== null && set !== null && t.labelSetId === set.id
      ? `${t.trackCount} tracks, ${t.pointCount} points; ${t.births} births, ${t.deaths} deaths, ${t.splits} splits, ${t.merges} merges${t.optimal ? "" : " (greedy matching on large graphs)"}`
      : "";
    this.more.hidden = set === null || state.rows.length >= state.totalComponents;
    this.more.textContent = `More rows (${state.rows.length} of ${state.totalComponents})`;
    this.renderRows();
  }

  private currentRender(): LabelRenderName {
    return this.state?.labelSet?.render ?? "dvr";
  }

  private sendDisplay(show: boolean, render: LabelRenderName): void {
    const set = this.state?.labelSet;
    if (set) this.actions.setDisplay(set.id, show, render);
  }

  private csv(kind: "components" | "tracks"): void {
    const set = this.state?.labelSet;
    if (set) this.actions.downloadCsv(set.id, kind);
  }

  private run(tracking: boolean): void {
    const form = {
      channel: this.context.selectedChannel,
      timepoint: this.context.timepoint,
      seed: Number(this.seed.input.value),
      threshold: Number(this.threshold.input.value),
      preset: this.preset.value as LabelPresetName,
    };
    if (tracking) {
      const checked = runTrackingMessage(
        { ...form, firstTimepoint: Number(this.first.input.value), lastTimepoint: Number(this.last.input.value) },
        this.context.dataset?.timepointCount ?? 1,
      );
      if (checked.ok) this.actions.runTracking(checked.message);
      else this.actions.showError(checked.error);
    } else {
      const checked = runBrainbowMessage(form);
      if (checked.ok) this.actions.runBrainbow(checked.message);
      else this.actions.showError(checked.error);
    }
  }

  private renderRows(): void {
    const state = this.state;
    const set = state?.labelSet ?? null;
    if (state === null || set === null) {
      this.tbody.replaceChildren();
      return;
    }
    const rows = sortRows(state.rows, this.sortKey, this.descending).slice(0, kComponentPage * 4);
    this.tbody.replaceChildren(
      ...rows.map((r) => {
        const selected = r.id === set.highlighted;
        const tr = el("tr", {
          class: selected ? "selected" : "",
          tabindex: "0",
          "data-component": String(r.id),
          "aria-selected": String(selected),
        }, [
          el("td", {}, [el("span", { class: "swatch", style: `background: ${rgbCss(r.color)}` })]),
          el("td", {}, [String(r.id)]),
          el("td", {}, [String(r.voxels)]),
          el("td", {}, [r.volumeUm3.toFixed(1)]),
          el("td", {}, [r.meanIntensity.toFixed(1)]),
        ]);
        const pick = () => {
          if (!this.context.canEdit) return;
          this.actions.highlight(set.id, selected ? null : r);
        };
        tr.addEventListener("click", pick);
        tr.addEventListener("keydown", (e) => {
          if (e.key === "Enter" || e.key === " ") {
            e.preventDefault();
            pick();
          }
        });
        return tr;
      }),
    );
  }
}
