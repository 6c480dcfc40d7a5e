// Reading the view canvas from the page: pixel statistics and waiting for frames.

// llvmpipe on a busy 2-core machine can take seconds per frame: waits are generous but bounded.
export const kSlowMs = Number(process.env.FLUOCAST_E2E_WAIT_MS ?? 120_000);

// Samples a grid of pixels of #view and returns summary numbers plus a coarse signature that
// changes when the image changes.
export async function sampleCanvas(page) {
  return page.evaluate(() => {
    const canvas = document.getElementById("view");
    const ctx = canvas.getContext("2d");
    const { width, height } = canvas;
    const data = ctx.getImageData(0, 0, width, height).data;
    const grid = 48;
    let nonblank = 0;
    let sum = 0;
    const signature = [];
    for (let gy = 0; gy < grid; ++gy) {
      for (let gx = 0; gx < grid; ++gx) {
        const x = Math.floor(((gx + 0.5) * width) / grid);
        const y = Math.floor(((gy + 0.5) * height) / grid);
        const i = (y * width + x) * 4;
        const v = data[i] + data[i + 1] + data[i + 2];
        sum += v;
        if (v > 30) ++nonblank;
        signature.push(v);
      }
    }
    return {
      width,
      height,
      frames: Number(canvas.dataset.frames ?? 0),
      frameSeq: Number(canvas.dataset.frameSeq ?? -1),
      tier: canvas.dataset.tier ?? "",
      renderMs: Number(canvas.dataset.renderMs ?? 0),
      nonblankFraction: nonblank / (grid * grid),
      mean: sum / (grid * grid * 3),
      signature,
    };
  });
}

// Mean absolute difference between two samples' signatures (0..765 per sample point).
export function signatureDistance(a, b) {
  if (a.signature.length !== b.signature.length) return Infinity;
  let d = 0;
  for (let i = 0; i < a.signature.length; ++i) d += Math.abs(a.signature[i] - b.signature[i]);
  return d / a.signature.length;
}

export async function waitFor(predicate, { timeoutMs = kSlowMs, intervalMs = 100, what = "condition" } = {}) {
  const deadline = Date.now() + timeoutMs;
  let last;
  while (Date.now() < deadline) {
    last = await predicate();
    if (last) return last;
    await new Promise((r) => setTimeout(r, intervalMs));
  }
  throw new Error(`timed out after ${timeoutMs} ms waiting for ${what}`);
}

// Waits until a frame newer than `afterFrames` is drawn and the image has content.
export async function waitForNonblankFrame(page, { afterFrames = 0, timeoutMs = kSlowMs } = {}) {
  return waitFor(
    async () => {
      const s = await sampleCanvas(page);
      return s.frames > afterFrames && s.nonblankFraction > 0.01 ? s : null;
    },
    { timeoutMs, what: "a nonblank frame" },
  );
}

// Waits until the image differs from `before` by at least `minDistance`.
export async function waitForChange(page, before, { minDistance = 2, timeoutMs = kSlowMs } = {}) {
  return waitFor(
    async () => {
      const s = await sampleCanvas(page);
      return s.frames > before.frames && signatureDistance(before, s) >= minDistance ? s : null;
    },
    { timeoutMs, what: "the image to change" },
  );
}

// Waits for the stream to settle: the newest frame is the still (full-quality) tier and no new
// frame came for `quietMs` — or for twice the newest frame's render time when that is longer (on a
// loaded llvmpipe a render takes seconds, and a still of an older camera can be followed by the
// still of the newest one). Any frame after that was caused by what the test does next.
export async function waitForQuiet(page, { quietMs = 500, timeoutMs = kSlowMs } = {}) {
  let last = await sampleCanvas(page);
  let since = Date.now();
  return waitFor(
    async () => {
      const s = await sampleCanvas(page);
      if (s.frames !== last.frames) {
        last = s;
        since = Date.now();
        return null;
      }
      const still = s.tier === "still" || s.tier === "—";
      const quiet = Math.max(quietMs, 2 * (s.renderMs || 0));
      return s.frames > 0 && still && Date.now() - since >= quiet ? s : null;
    },
    { timeoutMs, what: "the stream to settle on a still frame" },
  );
}
