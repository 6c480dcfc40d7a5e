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

// One row's live nodes. Rows are updated in place, keyed by job id: a progress report arrives up
// to 10 times a second, and a row rebuilt on each would swap its Cancel button out from under a
// pointer that is pressing it (the press lands on one node, the release on another: no click).
interface JobRow {
  readonly item: HTMLLIElement;
  readonly label: HTMLLabelElement;
  readonly bar: HTMLProgressElement;
  readonly status: HTMLSpanElement;
  readonly actions: HTMLSpanElement;
  actionsKey: string;
}

export class JobsPanel {
  readonly element: HTMLElement;
  private readonly list = el("ul", { class: "job-list", "aria-label": "Jobs", "aria-live": "polite" });
  private readonly empty = el("div", { class: "muted" }, ["No jobs running."]);
  private readonly rows = new Map<number, JobRow>();

  constructor(private readonly actions: JobActions) {
    this.element = el("div", { class: "jobs", "data-panel": "jobs" }, [el("h3", {}, ["Jobs"]), this.empty, this.list]);
  }

  render(state: Readonly<ClientState>, changed: ReadonlySet<StateKey>): void {
    if (!changed.has("jobs")) return;
    this.empty.hidden = state.jobs.length > 0;
    const listed = new Set(state.jobs.map((job) => job.jobId));
    for (const [jobId, row] of this.rows) {
      if (!listed.has(jobId)) {
        row.item.remove();
        this.rows.delete(jobId);
      }
    }
    const items = state.jobs.map((job) => {
      const row = this.rows.get(job.jobId) ?? this.createRow(job.jobId);
      this.update(row, job);
      return row.item;
    });
    // Only a new or dismissed job changes the order; moving nodes would drop the focus.
    const inOrder = items.length === this.list.children.length && items.every((item, i) => this.list.children[i] === item);
    if (!inOrder) {
      const focused = document.activeElement instanceof HTMLElement ? document.activeElement : null;
      this.list.replaceChildren(...items);
      if (focused?.isConnected === true && this.list.contains(focused)) focused.focus();
    }
  }

  private createRow(jobId: number): JobRow {
    const barId = `job-${jobId}-bar`;
    const label = el("label", { for: barId });
    const bar = el("progress", { id: barId, max: "1" });
    const status = el("span", { class: "job-status", "data-info": `job-${jobId}-status` });
    const actions = el("span", { class: "job-actions" });
    const item = el("li", { class: "job-row", "data-job": String(jobId) }, [label, bar, status, actions]);
    const row: JobRow = { item, label, bar, status, actions, actionsKey: "" };
    this.rows.set(jobId, row);
    return row;
  }

  private update(row: JobRow, job: JobInfo): void {
    const title = jobTitle(job);
    row.item.dataset["kind"] = job.kind;
    row.item.dataset["done"] = String(job.done);
    setText(row.label, title);
    row.bar.setAttribute("aria-label", `${title} progress`);
    // A job whose length is not known yet (a dataset read before its first plane) shows an
    // indeterminate bar (no value); every other bar shows its fraction.
    if (indeterminate(job)) row.bar.removeAttribute("value");
    else row.bar.value = job.done && !job.failed && !job.cancelled ? 1 : job.fraction;
    setText(row.status, jobStatus(job));
    // The buttons change only when the job's phase does; a focused button keeps its focus.
    const key = `${title}|${job.done}|${job.cancellable}|${job.download?.fileName ?? ""}`;
    if (key === row.actionsKey) return;
    row.actionsKey = key;
    const wasFocused = row.actions.contains(document.activeElement);
    const children: Node[] = [];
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
    row.actions.replaceChildren(...children);
    // Cancel turns into Dismiss when the job ends: keep the keyboard user on the row's button.
    if (wasFocused) row.actions.querySelector<HTMLElement>("button")?.focus();
  }
}

function setText(node: HTMLElement, text: string): void {
  if (node.textContent !== text) node.textContent = text;
}
