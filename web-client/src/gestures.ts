// Pointer input -> camera gestures, independent of the DOM so it can be unit-tested.
// Mouse: left drag orbits; right or middle drag, or shift/ctrl + left drag, pans; wheel zooms.
// Touch: one finger orbits; two fingers pinch-zoom and pan with their midpoint.

export type GestureAction =
  | { kind: "orbit"; dxPx: number; dyPx: number }
  | { kind: "pan"; dxPx: number; dyPx: number }
  | { kind: "zoom"; factor: number };

export interface PointerSample {
  id: number;
  x: number;
  y: number;
  button: number; // which button went down (pointerdown only)
  shiftKey: boolean;
  ctrlKey: boolean;
  pointerType: string; // "mouse" | "touch" | "pen"
}

type DragMode = "orbit" | "pan";

interface Tracked {
  x: number;
  y: number;
  mode: DragMode;
  touch: boolean;
}

const kMaxPointers = 10;

export class PointerGestures {
  private readonly pointers = new Map<number, Tracked>();
  private pinchDistance = 0;
  private pinchMidX = 0;
  private pinchMidY = 0;

  get active(): boolean {
    return this.pointers.size > 0;
  }

  down(p: PointerSample): void {
    if (this.pointers.size >= kMaxPointers) return;
    const panButton = p.button === 1 || p.button === 2 || p.shiftKey || p.ctrlKey;
    this.pointers.set(p.id, { x: p.x, y: p.y, mode: panButton ? "pan" : "orbit", touch: p.pointerType === "touch" });
    this.resetPinch();
  }

  move(p: PointerSample): GestureAction[] {
    const tracked = this.pointers.get(p.id);
    if (tracked === undefined) return [];
    const dx = p.x - tracked.x;
    const dy = p.y - tracked.y;
    tracked.x = p.x;
    tracked.y = p.y;
    const touches = [...this.pointers.values()].filter((t) => t.touch);
    if (touches.length >= 2 && tracked.touch) return this.pinch(touches);
    if (this.pointers.size !== 1 || (dx === 0 && dy === 0)) return [];
    return [{ kind: tracked.mode, dxPx: dx, dyPx: dy }];
  }

  up(id: number): void {
    this.pointers.delete(id);
    // The remaining finger continues from where it is now, without a jump.
    this.resetPinch();
  }

  cancelAll(): void {
    this.pointers.clear();
  }

  // deltaMode: 0 pixels, 1 lines, 2 pages (WheelEvent).
  static wheel(deltaY: number, deltaMode: number): GestureAction {
    const pixels = deltaMode === 1 ? deltaY * 16 : deltaMode === 2 ? deltaY * 400 : deltaY;
    const clamped = Math.min(Math.max(pixels, -500), 500);
    return { kind: "zoom", factor: Math.exp(-clamped * 0.0015) };
  }

  private resetPinch(): void {
    const touches = [...this.pointers.values()].filter((t) => t.touch);
    if (touches.length >= 2) {
      const [a, b] = touches as [Tracked, Tracked];
      this.pinchDistance = Math.hypot(a.x - b.x, a.y - b.y);
      this.pinchMidX = (a.x + b.x) / 2;
      this.pinchMidY = (a.y + b.y) / 2;
    }
  }

  private pinch(touches: Tracked[]): GestureAction[] {
    const [a, b] = touches as [Tracked, Tracked];
    const distance = Math.hypot(a.x - b.x, a.y - b.y);
    const midX = (a.x + b.x) / 2;
    const midY = (a.y + b.y) / 2;
    const actions: GestureAction[] = [];
    if (this.pinchDistance > 1 && distance > 1 && distance !== this.pinchDistance) {
      actions.push({ kind: "zoom", factor: distance / this.pinchDistance });
    }
    if (midX !== this.pinchMidX || midY !== this.pinchMidY) {
      actions.push({ kind: "pan", dxPx: midX - this.pinchMidX, dyPx: midY - this.pinchMidY });
    }
    this.pinchDistance = distance;
    this.pinchMidX = midX;
    this.pinchMidY = midY;
    return actions;
  }
}
