// Long jobs (dataset loading, movie export, segmentation, colorization): one row per job with a
// labelled progress bar, its message and Cancel; finished jobs show their outcome (and a download
// link) until dismissed.
import type { ClientState, StateKey } from "../store";
import { indeterminate, type JobInfo } from "../workbench_codec";
import { el } from "./controls";

export interface JobActions {
  cancel(jobId: number): void;
  dismiss(jobId: number): void;
}

const kKindNames: Record<string, string> = {
  movie: "Movie export",
  segmentation: "Segmentation",
  colorization: "Colorization",
  loading: "Loading",
};

export function jobTitle(job: JobInfo): string {
  if (job.title) return job.title;
  return kKindNames[job.kind] ?? (job.kind ? job.kind[0]!.toUpperCase() + job.kind.slice(1) : "Job");
}

export function jobStatus(job: JobInfo): string {
  if (job.cancelled) return "cancelled";
  if (job.failed) return `failed: ${job.message}`;
  if (job.done) return job.download ? "ready" : "done";
  if (job.queued) return "queued";
  if (indeterminate(job)) return job.message || "working";
  return `${Math.round(job.fraction * 100)} %${job.message ? ` — ${job.message}` : ""}`;
}

export class JobsPanel {
  readonly element: HTMLElement;
  private readonly list = el("ul", { class: "job-list", "aria-label": "Jobs", "aria-live": "polite" });
  private readonly empty = el("div", { class: "muted" }, ["No jobs running."]);

  constructor(private readonly actions: JobActions) {
    this.element = el("div", { class: "jobs", "data-panel": "jobs" }, [el("h3", {}, ["Jobs"]), this.empty, this.list]);
  }

  render(state: Readonly<ClientState>, changed: ReadonlySet<StateKey>): void {
    if (!changed.has("jobs")) return;
    this.empty.hidden = state.jobs.length > 0;
    const rows = state.jobs.map((job) => this.row(job));
    // Keep focus on a Cancel/Dismiss button that survives the re-render.
    const focused = document.activeElement instanceof HTMLElement ? document.activeElement.dataset["control"] : undefined;
    this.list.replaceChildren(...rows);
    if (focused !== undefined) this.list.querySelector<HTMLElement>(`[data-control="${focused}"]`)?.focus();
  }

  private row(job: JobInfo): HTMLElement {
    const title = jobTitle(job);
    const barId = `job-${job.jobId}-bar`;
    // A job whose length is not known yet (a dataset read before its first plane) shows an
    // indeterminate bar (no value); every other bar shows its fraction.
    const value = indeterminate(job) ? undefined : String(job.done && !job.failed && !job.cancelled ? 1 : job.fraction);
    const bar = el("progress", { id: barId, max: "1", value, "aria-label": `${title} progress` });
    const status = el("span", { class: "job-status", "data-info": `job-${job.jobId}-status` }, [jobStatus(job)]);
    const children: (Node | string)[] = [el("label", { for: barId }, [title]), bar, status];
    if (!job.done && job.cancellable) {
      const cancel = el("button", { type: "button", "data-control": `job-${job.jobId}-cancel`, "aria-label": `Cancel ${title}` }, ["Cancel"]);
      cancel.addEventListener("click", () => this.actions.cancel(job.jobId));
      children.push(cancel);
    }
    if (job.done) {
      // Downloads are one-time: the file was handed to the browser when the job finished.
      if (job.download) children.push(el("span", { class: "muted", "data-info": `job-${job.jobId}-file` }, [job.download.fileName]));
      const dismiss = el("button", { type: "button", "data-control": `job-${job.jobId}-dismiss`, "aria-label": `Dismiss ${title}` }, ["Dismiss"]);
      dismiss.addEventListener("click", () => this.actions.dismiss(job.jobId));
      children.push(dismiss);
    }
    return el("li", { class: "job-row", "data-job": String(job.jobId), "data-kind": job.kind, "data-done": String(job.done) }, children);
  }
}
