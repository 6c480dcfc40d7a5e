// The canvas that shows server frames. Frames decode off the main thread (createImageBitmap);
// a frame that finishes decoding after a newer one was drawn is dropped. The newest bitmap is
// kept so a resize can redraw at once instead of flashing black.

export class FrameView {
  private readonly context: CanvasRenderingContext2D;
  private newestDrawnSeq = -1;
  private current: ImageBitmap | null = null;
  private drawnCount = 0;

  constructor(readonly canvas: HTMLCanvasElement) {
    const context = canvas.getContext("2d", { alpha: false });
    if (context === null) throw new Error("this browser has no 2D canvas");
    this.context = context;
  }

  get framesDrawn(): number {
    return this.drawnCount;
  }

  resizeBuffer(width: number, height: number): void {
    if (this.canvas.width === width && this.canvas.height === height) return;
    this.canvas.width = width;
    this.canvas.height = height;
    if (this.current !== null) this.draw(this.current);
  }

  // Resolves true when the frame was drawn; rejects when the bytes are not a decodable image of
  // `mime` (JPEG, or PNG for lossless stills).
  async present(image: Uint8Array, seq: number, mime: "image/jpeg" | "image/png" = "image/jpeg"): Promise<boolean> {
    const bitmap = await createImageBitmap(new Blob([image as Uint8Array<ArrayBuffer>], { type: mime }));
    if (seq <= this.newestDrawnSeq) {
      bitmap.close();
      return false;
    }
    this.newestDrawnSeq = seq;
    this.current?.close();
    this.current = bitmap;
    this.draw(bitmap);
    ++this.drawnCount;
    this.canvas.dataset["frames"] = String(this.drawnCount);
    this.canvas.dataset["frameSeq"] = String(seq);
    return true;
  }

  // A new connection restarts the server's frame numbering.
  resetSequence(): void {
    this.newestDrawnSeq = -1;
  }

  toPngBlob(): Promise<Blob | null> {
    return new Promise((resolve) => this.canvas.toBlob((blob) => resolve(blob), "image/png"));
  }

  private draw(bitmap: ImageBitmap): void {
    // Interactive-tier frames may be smaller than the canvas: scale them to fill it.
    this.context.imageSmoothingEnabled = true;
    this.context.imageSmoothingQuality = "high";
    this.context.drawImage(bitmap, 0, 0, this.canvas.width, this.canvas.height);
  }
}
