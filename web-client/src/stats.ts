// Numbers for the quality overlay: frames per second and kB per frame over a sliding window, and
// input-to-frame latency from the ClientMessage.seq that each Frame echoes as input_seq.
// Fixed-size rings: nothing grows with the session's length.

class Ring<T> {
  private readonly items: (T | undefined)[];
  private start = 0;
  private count = 0;

  constructor(readonly capacity: number) {
    this.items = new Array<T | undefined>(capacity);
  }

  get size(): number {
    return this.count;
  }

  push(item: T): void {
    if (this.count < this.capacity) {
      this.items[(this.start + this.count) % this.capacity] = item;
      ++this.count;
    } else {
      this.items[this.start] = item;
      this.start = (this.start + 1) % this.capacity;
    }
  }

  at(index: number): T {
    return this.items[(this.start + index) % this.capacity] as T;
  }

  dropFront(n: number): void {
    const k = Math.min(n, this.count);
    for (let i = 0; i < k; ++i) this.items[(this.start + i) % this.capacity] = undefined;
    this.start = (this.start + k) % this.capacity;
    this.count -= k;
  }
}

interface FrameSample {
  timeMs: number;
  bytes: number;
}

export class FrameRateMeter {
  private readonly samples: Ring<FrameSample>;

  constructor(
    private readonly windowMs = 1000,
    capacity = 512,
  ) {
    this.samples = new Ring<FrameSample>(capacity);
  }

  record(timeMs: number, bytes: number): void {
    this.samples.push({ timeMs, bytes });
  }

  private expire(nowMs: number): void {
    let stale = 0;
    while (stale < this.samples.size && this.samples.at(stale).timeMs <= nowMs - this.windowMs) ++stale;
    this.samples.dropFront(stale);
  }

  framesPerSecond(nowMs: number): number {
    this.expire(nowMs);
    return (this.samples.size * 1000) / this.windowMs;
  }

  // Mean compressed size of the frames in the window, in kB (1000 bytes).
  kilobytesPerFrame(nowMs: number): number {
    this.expire(nowMs);
    if (this.samples.size === 0) return 0;
    let total = 0;
    for (let i = 0; i < this.samples.size; ++i) total += this.samples.at(i).bytes;
    return total / this.samples.size / 1000;
  }

  kilobitsPerSecond(nowMs: number): number {
    return this.kilobytesPerFrame(nowMs) * 8 * this.framesPerSecond(nowMs);
  }
}

interface InputSample {
  seq: number;
  timeMs: number;
}

// Remembers when recent inputs (camera, viewport, parameter changes) were sent. A frame that
// reflects input seq N measures the latency of the newest input with seq <= N that no earlier
// frame has measured; later frames of the same input (e.g. the still-tier refinement) measure
// nothing, so the number means "input to first visible response".
export class InputLatencyMeter {
  private readonly inputs: Ring<InputSample>;
  private readonly recent: Ring<number>;

  constructor(inputCapacity = 256, historyCapacity = 31) {
    this.inputs = new Ring<InputSample>(inputCapacity);
    this.recent = new Ring<number>(historyCapacity);
  }

  recordInput(seq: number, timeMs: number): void {
    this.inputs.push({ seq, timeMs });
  }

  // Returns the measured latency in ms, or null when the frame reflects no unmeasured input.
  onFrame(inputSeq: number, nowMs: number): number | null {
    let newest = -1;
    for (let i = 0; i < this.inputs.size && this.inputs.at(i).seq <= inputSeq; ++i) newest = i;
    if (newest < 0) return null;
    const latency = Math.max(0, nowMs - this.inputs.at(newest).timeMs);
    this.inputs.dropFront(newest + 1);
    this.recent.push(latency);
    return latency;
  }

  // Median of the recent measurements (robust against one slow frame), or null before any.
  medianMs(): number | null {
    if (this.recent.size === 0) return null;
    const values: number[] = [];
    for (let i = 0; i < this.recent.size; ++i) values.push(this.recent.at(i));
    values.sort((a, b) => a - b);
    const mid = values.length >> 1;
    return values.length % 2 === 1 ? (values[mid] as number) : ((values[mid - 1] as number) + (values[mid] as number)) / 2;
  }
}
