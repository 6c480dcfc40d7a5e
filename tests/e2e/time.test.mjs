// Issue #3 end to end: the dataset browser lists the server's --data-root, opening a time series
// from it switches the session's dataset (the time controls appear), scrubbing the time slider
// changes the image, and play advances the shown timepoint.
import assert from "node:assert/strict";
import { mkdirSync } from "node:fs";
import { join, resolve } from "node:path";
import { describe, it } from "node:test";
import { signatureDistance, waitFor, waitForChange, waitForQuiet } from "./lib/canvas.mjs";
import { artifactDir } from "./lib/server.mjs";
import { writeTiffStack } from "./lib/tiff.mjs";
import { control, useWorkbench } from "./lib/workbench.mjs";
const kTimepoints = 4;

// Timepoint t: a bright block that moves along x and grows, on a dim background.
function writeSeries(root) {
  mkdirSync(join(root, "series"), { recursive: true });
  for (let t = 0; t < kTimepoints; ++t) {
    writeTiffStack(join(root, "series", `cells_T${t}.tif`), {
      width: 32,
      height: 24,
      depth: 8,
      voxel: (x, y, z) => (x >= 2 + 6 * t && x < 8 + 6 * t && y >= 6 && y < 14 + 2 * t && z >= 2 && z < 6 ? 240 : 8),
    });
  }
}

describe("datasets and time", { timeout: 600_000 }, () => {
  const suite = useWorkbench({ width: 1000, height: 700, extraArgs: ["--still-delay-ms", "100"], dataRoot: writeSeries });

  it("the browser panel lists the data root with each dataset's info", async () => {
    const { page } = suite;
    const row = page.locator('[data-dataset="series"]');
    await row.waitFor({ timeout: 60_000 });
    const detail = await row.locator(".dataset-detail").textContent();
    assert.match(detail ?? "", /32×24×8 · 1 ch · 4 t · u8/);
    // The demo has one timepoint: no time controls yet.
    assert.equal(await page.locator('[data-panel="time"]').isHidden(), true);
  });

  it("opening a time series from the panel switches the dataset and shows the time controls", async () => {
    const { page } = suite;
    const before = await waitForQuiet(page);
    await page.locator('[data-dataset="series"]').locator(control("dataset-open")).click();
    await page.locator('[data-panel="time"]').waitFor({ state: "visible", timeout: 60_000 });
    await page.locator('[data-info="dataset"]').getByText("series").first().waitFor();
    const opened = await waitForChange(page, before, { minDistance: 1 });
    assert.ok(signatureDistance(before, opened) >= 1);
    assert.equal(await page.locator('[data-info="timepoint"]').textContent(), `1 / ${kTimepoints}`);
    await page.screenshot({ path: resolve(artifactDir, "time-series-opened.png") });
  });

  it("scrubbing the time slider changes the image", async () => {
    const { page } = suite;
    const before = await waitForQuiet(page);
    await page.locator(control("time-slider")).fill(String(kTimepoints - 1));
    const scrubbed = await waitForChange(page, before, { minDistance: 1 });
    assert.ok(signatureDistance(before, scrubbed) >= 1, "the image did not change with the timepoint");
    assert.equal(await page.locator('[data-info="timepoint"]').textContent(), `${kTimepoints} / ${kTimepoints}`);
    const back = await waitForQuiet(page);
    await page.locator(control("time-slider")).fill("1");
    await waitForChange(page, back, { minDistance: 1 });
  });

  it("play advances the shown timepoint and pause stops it", async () => {
    const { page } = suite;
    await page.locator(control("time-fps")).fill("4");
    await page.locator(control("time-fps")).press("Enter");
    await page.locator(control("time-loop")).check();
    await page.locator(control("time-play")).click();
    const label = page.locator('[data-info="timepoint"]');
    const seen = new Set();
    await waitFor(async () => {
      seen.add(await label.textContent());
      return seen.size >= 3;
    }, { timeoutMs: 60_000, intervalMs: 50, what: "three different timepoints while playing" });
    assert.equal(await page.locator(control("time-play")).textContent(), "Pause");
    await page.locator(control("time-play")).click();
    assert.equal(await page.locator(control("time-play")).textContent(), "Play");
  });
});
