// Output: "Save image" renders a lossless PNG at a chosen size on the server; "Export movie"
// renders a rotation or time sequence there (MP4 with ffmpeg, else a zip of PNGs). Both arrive as
// one-time downloads. The size fields start at the view's size.
import type { ClientState, StateKey } from "../store";
import { viewCount, type ViewLayout } from "../views";
import { kMaxMovieFrames, kMaxStillSide, type ExportTarget, type MovieAxis, type MovieKind, type MovieSettings } from "../workbench_codec";
import { el, radioGroup } from "./controls";
import type { JobsPanel } from "./jobs_panel";

export interface ExportActions {
  saveStill(width: number, height: number, target: ExportTarget): void;
  exportMovie(settings: MovieSettings): void;
}

let nextId = 0;
function numberField(label: string, name: string, value: number, min: number, max: number, step = 1): { element: HTMLElement; input: HTMLInputElement } {
  const id = `${name}-${++nextId}`;
  const input = el("input", { type: "number", id, min: String(min), max: String(max), step: String(step), value: String(value), "data-control": name });
  return { element: el("div", { class: "field" }, [el("label", { for: id }, [label]), input]), input };
}

export class ExportPanel {
  readonly element: HTMLElement;
  private readonly stillWidth = numberField("Width", "still-width", 1920, 1, kMaxStillSide);
  private readonly stillHeight = numberField("Height", "still-height", 1080, 1, kMaxStillSide);
  private readonly movieWidth = numberField("Width", "movie-width", 640, 1, kMaxStillSide);
  private readonly movieHeight = numberField("Height", "movie-height", 480, 1, kMaxStillSide);
  private readonly frames = numberField("Frames", "movie-frames", 36, 1, kMaxMovieFrames);
  private readonly fps = numberField("Frames/s", "movie-fps", 25, 1, 120);
  private readonly degrees = numberField("Degrees", "movie-degrees", 360, -36000, 36000, 15);
  private readonly kind;
  private readonly axis;
  private kindValue: MovieKind = "rotation";
  private axisValue: MovieAxis = "view-up";
  private sizedFromView = false;
  // Multi-view layouts: the whole layout as seen, or one view alone (stills and movies alike).
  private readonly targetId = `export-target-${++nextId}`;
  private readonly target = el("select", { id: this.targetId, "data-control": "export-target" });
  private readonly targetRow = el("div", { class: "field", hidden: "" }, [el("label", { for: this.targetId }, ["Shows"]), this.target]);
  private targetViews = 0;

  constructor(private readonly actions: ExportActions, jobs: JobsPanel) {
    this.kind = radioGroup<MovieKind>("Movie", "movie-kind", [
      { value: "rotation", label: "Rotation" },
      { value: "time", label: "Time sequence" },
    ], (k) => {
      this.kindValue = k;
      this.updateEnabled();
    });
    this.axis = radioGroup<MovieAxis>("Rotation axis", "movie-axis", [
      { value: "view-up", label: "View up" },
      { value: "x", label: "X" },
      { value: "y", label: "Y" },
      { value: "z", label: "Z" },
    ], (a) => (this.axisValue = a));
    this.kind.set("rotation");
    this.axis.set("view-up");
    const save = el("button", { type: "button", "data-control": "save-still", title: "Save image (s)" }, ["Save image (PNG)"]);
    save.addEventListener("click", () => this.saveStill());
    const movie = el("button", { type: "button", "data-control": "export-movie", title: "Export movie (x)" }, ["Export movie"]);
    movie.addEventListener("click", () => this.exportMovie());
    this.element = el("section", { "aria-labelledby": "export-title", "data-panel": "export" }, [
      el("h2", { id: "export-title" }, ["Export"]),
      this.targetRow,
      el("div", { class: "field-row", role: "group", "aria-label": "Image size in pixels" }, [this.stillWidth.element, this.stillHeight.element]),
      el("div", { class: "button-row" }, [save]),
      el("h3", {}, ["Movie"]),
      this.kind.element,
      el("div", { class: "field-row" }, [this.frames.element, this.fps.element, this.degrees.element]),
      this.axis.element,
      el("div", { class: "field-row", role: "group", "aria-label": "Movie size in pixels" }, [this.movieWidth.element, this.movieHeight.element]),
      el("div", { class: "button-row" }, [movie]),
      jobs.element,
    ]);
  }

  render(state: Readonly<ClientState>, changed: ReadonlySet<StateKey>, layout: ViewLayout = "single"): void {
    this.showTargets(viewCount(layout));
    if (changed.has("quality") && !this.sizedFromView && state.quality.width > 0 && state.quality.tier === "still") {
      // Start from the view's own size (what the user sees), once.
      this.sizedFromView = true;
      this.stillWidth.input.value = String(state.quality.width);
      this.stillHeight.input.value = String(state.quality.height);
    }
    if (changed.has("dataset")) this.updateEnabled(state);
  }

  saveStill(): void {
    this.actions.saveStill(Number(this.stillWidth.input.value), Number(this.stillHeight.input.value), this.chosenTarget());
  }

  exportMovie(): void {
    this.actions.exportMovie({
      target: this.chosenTarget(),
      kind: this.kindValue,
      degrees: Number(this.degrees.input.value),
      axis: this.axisValue,
      frames: Number(this.frames.input.value),
      fps: Number(this.fps.input.value),
      width: Number(this.movieWidth.input.value),
      height: Number(this.movieHeight.input.value),
    });
  }

  private chosenTarget(): ExportTarget {
    const value = this.target.value;
    return this.targetViews <= 1 || value === "" || value === "layout" ? "layout" : Number(value);
  }

  // One option per view of the layout shown (rebuilt when the count changes; the choice is kept
  // while that view still exists).
  private showTargets(views: number): void {
    if (views === this.targetViews) return;
    const kept = this.target.value;
    this.targetViews = views;
    const options = [el("option", { value: "layout" }, [views > 1 ? `Whole layout (${views} views)` : "The view"])];
    for (let v = 0; v < views && views > 1; ++v) options.push(el("option", { value: String(v) }, [`View ${v + 1} alone`]));
    this.target.replaceChildren(...options);
    this.target.value = kept !== "" && Number(kept) < views ? kept : "layout";
    this.targetRow.hidden = views <= 1;
  }

  private timepoints = 1;
  private updateEnabled(state?: Readonly<ClientState>): void {
    if (state !== undefined) this.timepoints = state.dataset?.timepointCount ?? 1;
    const rotation = this.kindValue === "rotation";
    this.degrees.input.disabled = !rotation;
    for (const input of this.axis.element.querySelectorAll("input")) input.disabled = !rotation;
    const timeInput = this.kind.element.querySelector<HTMLInputElement>('input[value="time"]');
    if (timeInput !== null) timeInput.disabled = this.timepoints < 2;
  }
}
