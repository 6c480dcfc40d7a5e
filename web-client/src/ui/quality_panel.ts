// "Stream quality" panel (issue #5): the frame-time budget, still delay, adaptive tier switching,
// still JPEG quality and lossless (PNG) stills of the view this client looks at (its own when looking around; the
// shared one needs the owner or a controller, so viewers who follow see it read-only).
import { kQualityLimits, mayChangeQuality, type QualitySettings, type RoleName } from "../presence";
import type { ClientState, StateKey } from "../store";
import { checkbox, el, section, slider } from "./controls";

export interface QualityActions {
  changeQuality(change: Partial<QualitySettings>): void;
}

export class QualityPanel {
  readonly element: HTMLElement;
  private readonly fields: HTMLFieldSetElement;
  private readonly budget;
  private readonly stillDelay;
  private readonly stillQuality;
  private readonly adaptive;
  private readonly lossless;
  private readonly scope = el("div", { class: "muted", "data-info": "quality-scope" });

  constructor(actions: QualityActions) {
    this.budget = slider({
      label: "Frame budget (ms)", name: "frame-budget", ...kQualityLimits.frameBudgetMs, step: 1, digits: 0,
      onChange: (v) => actions.changeQuality({ frameBudgetMs: v }),
    });
    this.stillDelay = slider({
      label: "Still delay (ms)", name: "still-delay", min: 0, max: 2000, step: 10, digits: 0,
      onChange: (v) => actions.changeQuality({ stillDelayMs: Math.round(v) }),
    });
    this.stillQuality = slider({
      label: "Still JPEG quality", name: "still-jpeg-quality", min: 30, max: kQualityLimits.stillJpegQuality.max, step: 1, digits: 0,
      onChange: (v) => actions.changeQuality({ stillJpegQuality: Math.round(v) }),
    });
    this.adaptive = checkbox("Adaptive quality while moving", "adaptive", (v) => actions.changeQuality({ adaptive: v }));
    this.lossless = checkbox("Lossless stills (PNG)", "still-lossless", (v) => actions.changeQuality({ stillLossless: v }));
    this.fields = el("fieldset", { class: "editable" }, [
      this.budget.element, this.stillDelay.element, this.adaptive.element, this.stillQuality.element, this.lossless.element,
    ]);
    this.element = section("Stream quality", "stream-quality", [this.scope, this.fields]);
  }

  render(state: Readonly<ClientState>, changed: ReadonlySet<StateKey>): void {
    if (!changed.has("viewQuality") && !changed.has("presence") && !changed.has("role")) return;
    const independent = state.presence?.participants.find((p) => p.clientId === state.clientId)?.independent ?? false;
    this.fields.disabled = !mayChangeQuality(state.role as RoleName, independent);
    this.scope.textContent = independent ? "Your own view" : "The shared view";
    const q = state.viewQuality;
    if (q === null) return;
    this.budget.set(q.frameBudgetMs);
    this.stillDelay.set(q.stillDelayMs);
    this.stillQuality.set(q.stillJpegQuality);
    this.adaptive.set(q.adaptive);
    this.lossless.set(q.stillLossless);
  }
}
