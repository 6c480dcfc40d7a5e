// Issue #8 end to end in the browser: run Synthetic Brainbow on the demo from the Labels panel,
// the component list fills, clicking a row highlights that component (and centres the camera on
// it), which changes the image; show/hide labels changes it back.
import assert from "node:assert/strict";
import { resolve } from "node:path";
import { describe, it } from "node:test";
import { signatureDistance, waitForChange, waitForQuiet } from "./lib/canvas.mjs";
import { artifactDir } from "./lib/server.mjs";
import { control, useWorkbench } from "./lib/workbench.mjs";

describe("labels panel", { timeout: 600_000 }, () => {
  const suite = useWorkbench({ width: 1000, height: 700, demoSize: "48x48x12" });

  it("Brainbow fills the component list and a row click changes the image", async () => {
    const { page } = suite;
    // The nucleus-like channel of the demo (channel 2), a short seeded run.
    await page.locator(control("channel-1-select")).click();
    await page.locator(control("labels-preset")).selectOption("tracking");
    await page.locator(control("labels-seed")).fill("3");
    const plain = await waitForQuiet(page);
    await page.locator(control("labels-run")).click();
    const rows = page.locator("[data-component]");
    await rows.first().waitFor({ timeout: 300_000 });
    const count = await rows.count();
    assert.ok(count >= 2, `component rows: ${count}`);
    assert.match(await page.locator('[data-info="labels-status"]').innerText(), /components/);
    const labelled = await waitForChange(page, plain, { minDistance: 1 });
    await page.screenshot({ path: resolve(artifactDir, "labels-brainbow.png") });

    const settled = await waitForQuiet(page);
    await rows.first().click();
    await page.locator("[data-component].selected").waitFor({ timeout: 30_000 });
    const highlighted = await waitForChange(page, settled, { minDistance: 1 });
    assert.ok(signatureDistance(settled, highlighted) >= 1, "the highlight should change the image");
    await page.screenshot({ path: resolve(artifactDir, "labels-highlight.png") });
    void labelled;

    const before = await waitForQuiet(page);
    await page.locator(control("labels-show")).uncheck();
    const hidden = await waitForChange(page, before, { minDistance: 1 });
    assert.ok(signatureDistance(before, hidden) >= 1, "hiding the labels should change the image");
  });

  it("sorting by ID reorders the rows", async () => {
    const { page } = suite;
    const ids = async () => page.locator("[data-component]").evaluateAll((rs) => rs.map((r) => Number(r.dataset.component)));
    await page.locator(control("labels-sort-id")).click();
    const ascending = await ids();
    assert.deepEqual(ascending, [...ascending].sort((a, b) => a - b));
  });
});
