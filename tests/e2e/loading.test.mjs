// Issue #7 point 3 end to end: opening a dataset shows a determinate progress bar with Cancel in
// the dataset browser and in the job list; cancelling it from the keyboard stops the read and the
// image and dataset shown before stay (the server still renders them).
import assert from "node:assert/strict";
import { join, resolve } from "node:path";
import { describe, it } from "node:test";
import { signatureDistance, waitFor, waitForChange, waitForQuiet } from "./lib/canvas.mjs";
import { artifactDir } from "./lib/server.mjs";
import { writeSharedStripTiffStack } from "./lib/tiff.mjs";
import { control, useWorkbench } from "./lib/workbench.mjs";

// 1024 x 1024 x 384 voxels to decode (a few kB on disk): a read that takes a while.
function writeSlowStack(root) {
  writeSharedStripTiffStack(join(root, "slow.tif"), {
    width: 1024,
    height: 1024,
    depth: 384,
    voxel: (x, y) => ((x ^ y) & 0x3f) + ((x * 7 + y * 13) % 5),
  });
}

describe("loading progress and cancel", { timeout: 300_000 }, () => {
  const suite = useWorkbench({ width: 1280, height: 800, extraArgs: ["--still-delay-ms", "100"], dataRoot: writeSlowStack });

  it("a load shows a growing bar with Cancel; cancelling by keyboard keeps the old image", async () => {
    const { page } = suite;
    const datasetBefore = await page.locator('[data-info="dataset"]').innerText();
    const before = await waitForQuiet(page);
    await page.locator('[data-dataset="slow.tif"]').locator(control("dataset-open")).click();

    // The browser's bar: determinate (a value) once the read reports, and the job row agrees.
    const loading = page.locator('[data-info="dataset-loading"]');
    await loading.waitFor({ state: "visible", timeout: 60_000 });
    const bar = loading.locator("progress");
    const first = await waitFor(async () => {
      const v = await bar.getAttribute("value");
      return v !== null && Number(v) > 0 ? Number(v) : null;
    }, { timeoutMs: 60_000, intervalMs: 20, what: "a determinate loading bar" });
    assert.ok(first < 1, `the read was over before it could be cancelled (${first})`);
    assert.match(await loading.locator('[data-info="dataset-load-status"]').innerText(), /^\d+ % — reading$/);
    assert.equal(await bar.getAttribute("aria-label"), "Opening slow.tif progress");
    const row = page.locator(".job-row[data-kind='loading']");
    assert.equal(await row.count(), 1);
    assert.equal(await page.locator('[data-dataset="slow.tif"]').locator(control("dataset-open")).isDisabled(), true);

    // Keyboard: focus Cancel and press Enter.
    const cancel = loading.locator(control("dataset-load-cancel"));
    assert.equal(await cancel.getAttribute("aria-label"), "Cancel Opening slow.tif");
    await cancel.focus();
    await page.keyboard.press("Enter");
    await page.screenshot({ path: resolve(artifactDir, "loading-progress.png") });
    await row.locator(".job-status", { hasText: "cancelled" }).waitFor({ timeout: 60_000 });
    await loading.waitFor({ state: "hidden", timeout: 10_000 });
    // The row keeps the bar where the read stopped.
    const stoppedAt = Number(await row.locator("progress").getAttribute("value"));
    // (1 when the cancel landed after the last page, while the read was still finishing: the
    // result is dropped all the same.)
    assert.ok(stoppedAt > 0 && stoppedAt <= 1, `stopped at ${stoppedAt}`);
    assert.equal(await row.locator("[data-control$='-cancel']").count(), 0, "a cancelled job has no Cancel");

    // The old dataset is still the one shown, the same image, and the server still renders it.
    assert.equal(await page.locator('[data-info="dataset"]').innerText(), datasetBefore);
    const after = await waitForQuiet(page);
    assert.ok(signatureDistance(before, after) < 2, `the image changed after the cancel (${signatureDistance(before, after)})`);
    assert.equal(await page.locator('[data-dataset="slow.tif"]').locator(control("dataset-open")).isEnabled(), true);
    // A view change renders the old dataset from another side.
    await page.locator(control("view-left")).click();
    await waitForChange(page, after, { minDistance: 1 });
    assert.equal(await page.locator('[data-info="dataset"]').innerText(), datasetBefore);
    await page.screenshot({ path: resolve(artifactDir, "loading-cancelled.png") });
    assert.deepEqual(suite.browser.problems, []);
  });
});
