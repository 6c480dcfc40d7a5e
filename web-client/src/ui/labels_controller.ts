// Connects the Labels panel to the connection and the store: sends the panel's requests, feeds the
// server's label messages into LabelModel, pages the component list, centres the camera on a
// clicked component and saves CSV downloads. app.ts only forwards messages and state here.
import type { CameraState } from "../camera";
import { datasetExtentUm, pb, u64 } from "../protocol";
import type { ClientState } from "../store";
import { cameraOnComponent, csvKindName, kComponentPage, LabelModel, renderToProto, type JobView } from "./labels_model";
import { LabelsPanel } from "./labels_panel";

export interface LabelHost {
  send(message: Omit<pb.IClientMessage, "seq">): void;
  changeCamera(camera: CameraState): void;
  state(): Readonly<ClientState>;
  showError(message: string): void;
}

const kCsvKinds = {
  components: pb.LabelCsvKind.LABEL_CSV_KIND_COMPONENTS,
  tracks: pb.LabelCsvKind.LABEL_CSV_KIND_TRACKS,
  "track-events": pb.LabelCsvKind.LABEL_CSV_KIND_TRACK_EVENTS,
} as const;

export class LabelsController {
  readonly model = new LabelModel();
  readonly panel: LabelsPanel;
  private labelJobId = 0;

  constructor(private readonly host: LabelHost) {
    this.panel = new LabelsPanel({
      runBrainbow: (m) => host.send({ runBrainbow: m }),
      runTracking: (m) => host.send({ runTracking: m }),
      runSelectionComponents: (m) => host.send({ runSelectionComponents: m }),
      cancelJob: (jobId) => host.send({ cancelJob: { jobId } }),
      setDisplay: (id, show, render) => host.send({ setLabelDisplay: { labelSetId: id, showLabels: show, render: renderToProto(render) } }),
      highlight: (id, row) => {
        host.send({ highlightComponent: { labelSetId: id, componentId: row?.id ?? 0 } });
        const dataset = host.state().dataset;
        if (row !== null && dataset !== null) host.changeCamera(cameraOnComponent(host.state().camera, row.centroidUm, datasetExtentUm(dataset)));
      },
      requestPage: (id, offset) => host.send({ requestComponents: { labelSetId: id, offset, limit: kComponentPage } }),
      downloadCsv: (id, kind) => host.send({ requestLabelCsv: { labelSetId: id, kind: kCsvKinds[kind] } }),
      showError: (message) => host.showError(message),
    });
  }

  get element(): HTMLElement {
    return this.panel.element;
  }

  // Returns true when the message was a label message.
  onMessage(message: pb.ServerMessage): boolean {
    switch (message.msg) {
      case "labelState":
        if (message.labelState) this.model.applyLabelState(message.labelState);
        break;
      case "componentList":
        if (message.componentList) this.model.applyComponentList(message.componentList);
        break;
      case "tracks":
        if (message.tracks) this.model.applyTracks(message.tracks);
        break;
      case "labelCsv":
        if (message.labelCsv) this.save(message.labelCsv);
        break;
      case "jobProgress":
        if (message.jobProgress) this.onProgress(message.jobProgress);
        break;
      default:
        return false;
    }
    this.refresh();
    return true;
  }

  refresh(): void {
    const s = this.host.state();
    this.panel.update(this.model.state, {
      dataset: s.dataset,
      timepoint: s.scene?.timepoint ?? 0,
      selectedChannel: s.selectedChannel,
      canEdit: s.role !== "viewer" && s.role !== "",
      channelCount: s.scene?.channels.length ?? s.dataset?.channelCount ?? 0,
    });
  }

  private onProgress(p: pb.IJobProgress): void {
    const kind = p.kind ?? "";
    const id = u64(p.jobId);
    if (kind !== "brainbow" && kind !== "tracking" && kind !== "components" && id !== this.labelJobId) return;
    this.labelJobId = id;
    const state = p.state ?? pb.JobState.JOB_STATE_UNSPECIFIED;
    const running = state === pb.JobState.JOB_STATE_QUEUED || state === pb.JobState.JOB_STATE_RUNNING;
    const message = state === pb.JobState.JOB_STATE_CANCELLED ? "cancelled" : p.message ?? "";
    const job: JobView = { id, kind, fraction: p.fraction ?? 0, message, running };
    if (state === pb.JobState.JOB_STATE_FAILED) this.host.showError(p.message || "the label job failed");
    this.model.applyJob(job);
  }

  private save(csv: pb.ILabelCsv): void {
    // A copy into a plain ArrayBuffer (the decoded field may view a shared buffer).
    const bytes = new Uint8Array(csv.csv ?? new Uint8Array());
    const blob = new Blob([bytes.buffer as ArrayBuffer], { type: "text/csv" });
    const link = document.createElement("a");
    link.href = URL.createObjectURL(blob);
    link.download = csv.filename || `${csvKindName(csv.kind)}.csv`;
    link.dataset["csvKind"] = csvKindName(csv.kind);
    link.click();
    setTimeout(() => URL.revokeObjectURL(link.href), 10_000);
    if (csv.truncated) this.host.showError("the CSV was cut at 8 MiB; use the fluocast brainbow/track commands for the full table");
  }
}
