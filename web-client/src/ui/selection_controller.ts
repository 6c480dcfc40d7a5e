// Connects paint selection to the app: in paint mode the pointer paints strokes (the camera does
// not move), the brush circles show at once as a local preview, and the finished stroke goes to
// the server as one Brush message; SelectionState and SelectionExport come back here.
import { pb } from "../protocol";
import type { ClientState } from "../store";
import {
  brushCommandForKey,
  brushToProto,
  effectivePressure,
  selectionFromProto,
  StrokeRecorder,
  type SelectionSummary,
} from "./brush";
import { BrushPanel, BrushPreview, type ChannelOpName, type SelectionAction } from "./brush_panel";

const kPreviewHoldMs = 3000;

export interface SelectionHost {
  panel: HTMLElement;
  canvas: HTMLCanvasElement;
  send(message: Omit<pb.IClientMessage, "seq">): void;
  state(): Readonly<ClientState>;
  camera(): pb.ICamera;
  viewport(): { width: number; height: number };
  info(message: string): void;
}

const kActions: Record<SelectionAction, pb.SelectionCommand.Action> = {
  undo: pb.SelectionCommand.Action.ACTION_UNDO,
  redo: pb.SelectionCommand.Action.ACTION_REDO,
  clear: pb.SelectionCommand.Action.ACTION_CLEAR,
  extract: pb.SelectionCommand.Action.ACTION_EXTRACT_TO_CHANNEL,
  delete: pb.SelectionCommand.Action.ACTION_DELETE_FROM_CHANNEL,
  export: pb.SelectionCommand.Action.ACTION_EXPORT_TIFF,
};

const kOps: Record<ChannelOpName, pb.ChannelOp> = {
  add: pb.ChannelOp.CHANNEL_OP_ADD,
  subtract: pb.ChannelOp.CHANNEL_OP_SUBTRACT,
  divide: pb.ChannelOp.CHANNEL_OP_DIVIDE,
  min: pb.ChannelOp.CHANNEL_OP_MIN,
  invert: pb.ChannelOp.CHANNEL_OP_INVERT,
};

export class SelectionController {
  private readonly panel: BrushPanel;
  private readonly preview: BrushPreview;
  private stroke: { pointerId: number; recorder: StrokeRecorder; camera: pb.ICamera } | null = null;
  private nextStrokeId = 1;
  private readonly selections = new Map<number, SelectionSummary>();

  constructor(private readonly host: SelectionHost) {
    this.panel = new BrushPanel({
      setPainting: (on) => {
        host.canvas.classList.toggle("painting", on);
        host.canvas.dataset["painting"] = String(on);
        if (!on) this.cancelStroke();
      },
      selectionCommand: (action) => this.command(action),
      channelCalculation: (op, a, b) =>
        host.send({ channelCalculation: { op: kOps[op], channelA: a, channelB: b } }),
    });
    host.panel.append(this.panel.element);
    const overlay = document.createElement("canvas");
    overlay.className = "brush-preview";
    overlay.setAttribute("aria-hidden", "true");
    overlay.style.cssText = "position:absolute;inset:0;width:100%;height:100%;pointer-events:none;";
    host.canvas.insertAdjacentElement("afterend", overlay);
    this.preview = new BrushPreview(overlay);
  }

  get painting(): boolean {
    return this.panel.painting;
  }

  // ---- pointer (true: the event belongs to the brush) ----

  pointerDown(e: PointerEvent): boolean {
    if (!this.panel.painting || e.button !== 0 || this.host.state().role === "viewer") return false;
    const view = this.host.viewport();
    this.stroke = { pointerId: e.pointerId, recorder: new StrokeRecorder(view.width, view.height), camera: this.host.camera() };
    this.addPoint(e);
    return true;
  }

  pointerMove(e: PointerEvent): boolean {
    if (this.stroke === null || e.pointerId !== this.stroke.pointerId) return this.panel.painting && this.stroke !== null;
    const events = typeof e.getCoalescedEvents === "function" ? e.getCoalescedEvents() : [];
    for (const ev of events.length > 0 ? events : [e]) this.addPoint(ev);
    return true;
  }

  pointerUp(e: PointerEvent): boolean {
    if (this.stroke === null || e.pointerId !== this.stroke.pointerId) return false;
    const { recorder, camera } = this.stroke;
    this.stroke = null;
    if (recorder.length === 0) return true;
    const state = this.host.state();
    const brush = brushToProto(recorder, this.panel.brush, state.selectedChannel, camera, this.nextStrokeId++);
    this.host.send({ brush });
    this.preview.hideAfter(kPreviewHoldMs);
    return true;
  }

  // ---- keys (true: handled) ----

  key(e: KeyboardEvent, editable: boolean): boolean {
    const command = brushCommandForKey(
      { key: e.key, ctrlKey: e.ctrlKey, metaKey: e.metaKey, shiftKey: e.shiftKey, altKey: e.altKey, targetIsEditable: editable },
      this.panel.painting,
    );
    if (command === null) return false;
    switch (command.kind) {
      case "tool": this.panel.setTool(command.tool); break;
      case "leave": this.panel.setPainting(false); break;
      case "undo": this.command("undo"); break;
      case "redo": this.command("redo"); break;
    }
    return true;
  }

  // ---- server ----

  onSelectionState(m: pb.ISelectionState): void {
    const s = selectionFromProto(m);
    this.selections.set(s.channelIndex, s);
    this.render(this.host.state());
    // The tinted frame follows right behind; the preview has done its job.
    this.preview.hideAfter(150);
  }

  onExport(m: pb.ISelectionExport): void {
    const bytes = new Uint8Array(m.tiff ?? new Uint8Array()); // a copy on a plain ArrayBuffer
    const blob = new Blob([bytes], { type: "image/tiff" });
    const link = document.createElement("a");
    link.href = URL.createObjectURL(blob);
    link.download = m.fileName || "selection.tif";
    link.click();
    setTimeout(() => URL.revokeObjectURL(link.href), 10_000);
    this.host.info(`selection exported (${Number(m.selectedVoxels ?? 0)} voxels)`);
  }

  render(state: Readonly<ClientState>): void {
    this.panel.showSelection(this.selections.get(state.selectedChannel));
    const names = state.dataset?.channels.map((c, i) => c.name || `channel ${i}`) ?? [];
    this.panel.setChannels(names);
  }

  private command(action: SelectionAction): void {
    this.host.send({ selectionCommand: { channelIndex: this.host.state().selectedChannel, action: kActions[action] } });
  }

  private cancelStroke(): void {
    this.stroke = null;
    this.preview.clear();
  }

  private addPoint(e: PointerEvent): void {
    if (this.stroke === null) return;
    const rect = this.host.canvas.getBoundingClientRect();
    const view = this.stroke.recorder.viewport;
    const x = ((e.clientX - rect.left) / Math.max(rect.width, 1)) * view.width;
    const y = ((e.clientY - rect.top) / Math.max(rect.height, 1)) * view.height;
    if (this.stroke.recorder.add(x, y, effectivePressure(e.pointerType, e.pressure))) {
      this.preview.show(this.stroke.recorder.strokePoints, view, this.panel.brush);
    }
  }
}
