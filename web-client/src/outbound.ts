// Outbound input coalescing: at most one message per key (camera, one channel, view, …) per
// animation frame, latest wins (Neuroglancer's animation_frame_debounce). The map holds one entry
// per key, so it cannot grow with input rate.

export type Scheduler = (run: () => void) => void;

export class LatestPerKey<T> {
  private readonly pending = new Map<string, T>();
  private scheduled = false;

  constructor(
    private readonly schedule: Scheduler,
    private readonly deliver: (key: string, value: T) => void,
  ) {}

  put(key: string, value: T): void {
    // Re-inserting moves the key to the end: delivery follows the order of the latest edits.
    this.pending.delete(key);
    this.pending.set(key, value);
    if (this.scheduled) return;
    this.scheduled = true;
    this.schedule(() => this.flush());
  }

  flush(): void {
    this.scheduled = false;
    const items = [...this.pending];
    this.pending.clear();
    for (const [key, value] of items) this.deliver(key, value);
  }

  clear(): void {
    this.pending.clear();
  }

  get size(): number {
    return this.pending.size;
  }
}

// Trailing-edge debounce (resize → Viewport).
export function debounce(run: () => void, delayMs: number): () => void {
  let timer: ReturnType<typeof setTimeout> | null = null;
  return () => {
    if (timer !== null) clearTimeout(timer);
    timer = setTimeout(() => {
      timer = null;
      run();
    }, delayMs);
  };
}
