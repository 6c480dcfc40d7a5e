// The size the server renders at: the canvas's CSS size times devicePixelRatio, with the ratio
// capped (a 3x phone needs no 3x frames) and each side capped (GL and bandwidth limits).

export interface ViewportLimits {
  maxPixelRatio: number;
  maxSide: number;
}

export const kDefaultViewportLimits: ViewportLimits = Object.freeze({ maxPixelRatio: 2, maxSide: 4096 });

export interface PixelSize {
  width: number;
  height: number;
}

export function deviceViewport(
  cssWidth: number,
  cssHeight: number,
  devicePixelRatio: number,
  limits: ViewportLimits = kDefaultViewportLimits,
): PixelSize {
  const ratio = Number.isFinite(devicePixelRatio) && devicePixelRatio > 0 ? Math.min(devicePixelRatio, limits.maxPixelRatio) : 1;
  let width = Math.max(0, Number.isFinite(cssWidth) ? cssWidth : 0) * ratio;
  let height = Math.max(0, Number.isFinite(cssHeight) ? cssHeight : 0) * ratio;
  // Shrink both sides by the same factor so the aspect ratio survives the cap.
  const over = Math.max(width / limits.maxSide, height / limits.maxSide, 1);
  width /= over;
  height /= over;
  return { width: Math.max(1, Math.round(width)), height: Math.max(1, Math.round(height)) };
}

export function sameSize(a: PixelSize | null, b: PixelSize): boolean {
  return a !== null && a.width === b.width && a.height === b.height;
}
