// The "Datasets" panel section: what the server's data roots hold (ListDatasets), with the
// metadata of each, and an Open button (owner/controller). Rows come from browserRows().
import type { ClientState, StateKey } from "../store";
import { el, section } from "./controls";
import { browserRows } from "./time_model";

export interface BrowserActions {
  refresh(): void;
  open(path: string): void;
}

export class DatasetBrowser {
  private readonly list = el("ul", { class: "dataset-list", "aria-label": "Datasets on the server" });
  private readonly note = el("div", { class: "muted", "data-info": "datasets-note" }, ["not listed yet"]);

  constructor(parent: HTMLElement, private readonly actions: BrowserActions) {
    const refresh = el("button", { type: "button", "data-control": "datasets-refresh" }, ["Refresh"]);
    refresh.addEventListener("click", () => actions.refresh());
    parent.append(section("Datasets", "datasets", [el("div", { class: "button-row" }, [refresh]), this.note, this.list]));
  }

  render(state: Readonly<ClientState>, changed: ReadonlySet<StateKey>): void {
    if (!changed.has("datasets") && !changed.has("role") && !changed.has("scene")) return;
    const rows = browserRows(state);
    if (state.datasets === null) this.note.textContent = "not listed yet";
    else if (rows.length === 0) this.note.textContent = "no datasets under the server's data roots";
    else this.note.textContent = state.datasetsTruncated ? `first ${rows.length} datasets` : `${rows.length} dataset${rows.length === 1 ? "" : "s"}`;
    this.list.replaceChildren(
      ...rows.map((row) => {
        const open = el("button", { type: "button", "data-control": "dataset-open", title: `Open ${row.title}` }, [row.current ? "Shown" : "Open"]);
        open.disabled = !row.openable || row.current;
        open.addEventListener("click", () => this.actions.open(row.path));
        return el("li", { class: row.current ? "dataset-row current" : "dataset-row", "data-dataset": row.path }, [
          el("div", { class: "dataset-title" }, [row.title]),
          el("div", { class: "muted dataset-detail" }, [row.detail]),
          open,
        ]);
      }),
    );
  }
}
