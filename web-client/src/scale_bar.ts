// Scale bar: a "nice" length (1, 2 or 5 × 10^k µm) whose bar is close to a target on-screen width.

export interface ScaleBar {
  lengthUm: number;
  widthPx: number;
  label: string;
}

export function formatMicrons(um: number): string {
  if (um >= 1000) return `${+(um / 1000).toPrecision(3)} mm`;
  if (um < 1) return `${+(um * 1000).toPrecision(3)} nm`;
  return `${+um.toPrecision(3)} µm`;
}

// umPerPx: world size of one CSS pixel at the focal plane; targetPx: wanted bar width.
export function chooseScaleBar(umPerPx: number, targetPx = 120): ScaleBar | null {
  if (!Number.isFinite(umPerPx) || umPerPx <= 0 || targetPx <= 0) return null;
  const wanted = umPerPx * targetPx;
  const decade = 10 ** Math.floor(Math.log10(wanted));
  let best = decade;
  for (const step of [1, 2, 5, 10]) {
    if (step * decade <= wanted) best = step * decade;
  }
  return { lengthUm: best, widthPx: best / umPerPx, label: formatMicrons(best) };
}
