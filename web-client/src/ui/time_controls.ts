// The "Time" panel section: timepoint slider with play/pause, fps and loop (hidden for
// single-timepoint datasets). Every value shown comes from the store through timeView().
import type { Playback } from "../protocol";
import type { ClientState, StateKey } from "../store";
import { el, section } from "./controls";
import { kMaxFps, kMinFps, parseFps, timeView } from "./time_model";

export interface TimeActions {
  seek(timepoint: number): void;
  setPlayback(change: Partial<Playback>): void;
}

export class TimeControls {
  private readonly root: HTMLElement;
  private readonly slider = el("input", { type: "range", min: "0", max: "0", step: "1", "data-control": "time-slider", "aria-label": "Timepoint" });
  private readonly label = el("output", { "data-info": "timepoint", "aria-live": "off" });
  private readonly play = el("button", { type: "button", "data-control": "time-play", "aria-pressed": "false" }, ["Play"]);
  private readonly fps = el("input", {
    type: "number", min: String(kMinFps), max: String(kMaxFps), step: "0.5", "data-control": "time-fps", "aria-label": "Frames per second",
  });
  private readonly loop = el("input", { type: "checkbox", id: "time-loop", "data-control": "time-loop" });
  private dragging = false;

  constructor(parent: HTMLElement, actions: TimeActions, private readonly getState: () => Readonly<ClientState>) {
    this.slider.addEventListener("pointerdown", () => (this.dragging = true));
    this.slider.addEventListener("pointerup", () => (this.dragging = false));
    this.slider.addEventListener("input", () => actions.seek(Number(this.slider.value)));
    this.play.addEventListener("click", () => actions.setPlayback({ playing: !timeView(this.getState()).playback.playing }));
    const commitFps = () => {
      const v = parseFps(this.fps.value);
      if (v !== null) actions.setPlayback({ fps: v });
    };
    this.fps.addEventListener("change", commitFps);
    this.loop.addEventListener("change", () => actions.setPlayback({ loop: this.loop.checked }));
    this.root = section("Time", "time", [
      el("div", { class: "time-row" }, [this.play, this.slider, this.label]),
      el("div", { class: "time-row" }, [
        el("label", {}, ["fps ", this.fps]),
        el("span", { class: "check" }, [this.loop, el("label", { for: "time-loop" }, ["Loop"])]),
      ]),
    ]);
    this.root.hidden = true;
    parent.prepend(this.root);
  }

  render(state: Readonly<ClientState>, changed: ReadonlySet<StateKey>): void {
    if (!changed.has("dataset") && !changed.has("scene") && !changed.has("shownTimepoint") && !changed.has("role")) return;
    const view = timeView(state);
    this.root.hidden = !view.visible;
    if (!view.visible) return;
    this.slider.max = String(view.max);
    if (!this.dragging) this.slider.value = String(view.value);
    this.label.textContent = view.label;
    this.play.textContent = view.playback.playing ? "Pause" : "Play";
    this.play.setAttribute("aria-pressed", String(view.playback.playing));
    if (document.activeElement !== this.fps) this.fps.value = String(view.playback.fps);
    this.loop.checked = view.playback.loop;
    for (const input of [this.slider, this.play, this.fps, this.loop]) input.disabled = !view.editable;
  }
}
