// The "Datasets" panel section: what the server's data roots hold (ListDatasets), with the
// metadata of each, and an Open button (owner/controller). Rows come from browserRows(). While a
// dataset is read, its progress bar and Cancel sit here too (the same job as in the job list,
// from the same store entry), and the Open buttons wait.
import type { ClientState, StateKey } from "../store";
import { indeterminate, runningLoad } from "../workbench_codec";
import { el, section } from "./controls";
import { jobStatus, jobTitle } from "./jobs_panel";
import { browserRows } from "./time_model";

export interface BrowserActions {
  refresh(): void;
  open(path: string): void;
  cancel(jobId: number): void;
}

export class DatasetBrowser {
  private readonly list = el("ul", { class: "dataset-list", "aria-label": "Datasets on the server" });
  private readonly note = el("div", { class: "muted", "data-info": "datasets-note" }, ["not listed yet"]);

  constructor(parent: HTMLElement, private readonly actions: BrowserActions) {
    const refresh = el("button", { type: "button", "data-control": "datasets-refresh" }, ["Refresh"]);
    refresh.addEventListener("click", () => actions.refresh());
    parent.append(
      section("Datasets", "datasets", [el("div", { class: "button-row" }, [refresh]), this.note, this.list, this.loading]),
    );
    this.loadCancel.addEventListener("click", () => {
      const jobId = Number(this.loading.dataset["job"]);
      if (jobId > 0) this.actions.cancel(jobId);
    });
  }

  private readonly loadLabel = el("label", { for: "dataset-load-bar" });
  private readonly loadBar = el("progress", { id: "dataset-load-bar", max: "1" });
  private readonly loadStatus = el("span", { class: "job-status", "data-info": "dataset-load-status" });
  private readonly loadCancel = el("button", { type: "button", "data-control": "dataset-load-cancel" }, ["Cancel"]);
  private readonly loading = el("div", { class: "dataset-loading", "data-info": "dataset-loading", hidden: "" }, [
    this.loadLabel,
    this.loadBar,
    this.loadStatus,
    this.loadCancel,
  ]);
  private loadShown = false;

  render(state: Readonly<ClientState>, changed: ReadonlySet<StateKey>): void {
    if (changed.has("jobs") || changed.has("role")) this.renderLoad(state);
    if (!changed.has("datasets") && !changed.has("role") && !changed.has("scene") && !changed.has("jobs")) return;
    const loadRunning = runningLoad(state.jobs) !== undefined;
    if (changed.has("jobs") && !changed.has("datasets") && !changed.has("role") && !changed.has("scene")) {
      // Only the load changed: keep the rows (and the focus on them), update the Open buttons.
      if (loadRunning === this.loadShown) return;
    }
    this.loadShown = loadRunning;
    const rows = browserRows(state);
    if (state.datasets === null) this.note.textContent = "not listed yet";
    else if (rows.length === 0) this.note.textContent = "no datasets under the server's data roots";
    else this.note.textContent = state.datasetsTruncated ? `first ${rows.length} datasets` : `${rows.length} dataset${rows.length === 1 ? "" : "s"}`;
    this.list.replaceChildren(
      ...rows.map((row) => {
        const open = el("button", { type: "button", "data-control": "dataset-open", title: `Open ${row.title}` }, [row.current ? "Shown" : "Open"]);
        open.disabled = !row.openable || row.current || loadRunning;
        open.addEventListener("click", () => this.actions.open(row.path));
        return el("li", { class: row.current ? "dataset-row current" : "dataset-row", "data-dataset": row.path }, [
          el("div", { class: "dataset-title" }, [row.title]),
          el("div", { class: "muted dataset-detail" }, [row.detail]),
          open,
        ]);
      }),
    );
  }

  private renderLoad(state: Readonly<ClientState>): void {
    const job = runningLoad(state.jobs);
    this.loading.hidden = job === undefined;
    if (job === undefined) {
      delete this.loading.dataset["job"];
      return;
    }
    const title = jobTitle(job);
    this.loading.dataset["job"] = String(job.jobId);
    this.loadLabel.textContent = title;
    this.loadBar.setAttribute("aria-label", `${title} progress`);
    // No value: an indeterminate bar until the read knows its length.
    if (indeterminate(job)) this.loadBar.removeAttribute("value");
    else this.loadBar.value = job.fraction;
    this.loadStatus.textContent = jobStatus(job);
    const mayCancel = job.cancellable && (state.role === "owner" || state.role === "controller");
    this.loadCancel.hidden = !mayCancel;
    this.loadCancel.setAttribute("aria-label", `Cancel ${title}`);
  }
}
