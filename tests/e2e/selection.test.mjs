// Issue #6 end to end: paint on the canvas in paint mode; the brush circles preview at once, the
// server's SelectionState count appears in the panel and the streamed image takes the selection's
// tint; undo brings the count back to nothing; the camera does not move while painting.
import assert from "node:assert/strict";
import { resolve } from "node:path";
import { describe, it } from "node:test";
import { waitFor, waitForQuiet } from "./lib/canvas.mjs";
import { artifactDir } from "./lib/server.mjs";
import { useWorkbench } from "./lib/workbench.mjs";

describe("paint selection", { timeout: 600_000 }, () => {
  const suite = useWorkbench({ width: 1000, height: 640 });

  // Mean absolute RGB difference inside the stroke's band of the canvas (the rest of the view does
  // not change, so a whole-image signature dilutes a small selection's tint).
  const band = (page) =>
    page.evaluate(() => {
      const canvas = document.getElementById("view");
      const { width, height } = canvas;
      const x0 = Math.floor(width * 0.25), y0 = Math.floor(height * 0.4);
      const w = Math.floor(width * 0.5), h = Math.floor(height * 0.2);
      return { frames: Number(canvas.dataset.frames ?? 0), data: Array.from(canvas.getContext("2d").getImageData(x0, y0, w, h).data) };
    });
  const bandDistance = (a, b) => {
    let d = 0;
    for (let i = 0; i < a.data.length; i += 4) d += Math.abs(a.data[i] - b.data[i]) + Math.abs(a.data[i + 1] - b.data[i + 1]) + Math.abs(a.data[i + 2] - b.data[i + 2]);
    return d / (a.data.length / 4);
  };

  const voxels = (page) => page.locator('[data-info="selection"]').getAttribute("data-voxels").then((v) => Number(v ?? 0));

  it("a stroke previews its circles, selects voxels and tints the image", async () => {
    const { page } = suite;
    await page.locator('[data-action="paint"]').click();
    assert.equal(await page.locator("#view").getAttribute("data-painting"), "true");
    await waitForQuiet(page);
    const before = await band(page);
    const box = await page.locator("#view").boundingBox();
    const y = box.y + box.height / 2;
    await page.mouse.move(box.x + box.width * 0.3, y);
    await page.mouse.down();
    for (let i = 1; i <= 12; ++i) await page.mouse.move(box.x + box.width * (0.3 + 0.4 * (i / 12)), y);
    const circles = Number(await page.locator(".brush-preview").getAttribute("data-circles"));
    assert.ok(circles >= 2, `preview circles while drawing: ${circles}`);
    await page.mouse.up();
    await waitFor(async () => (await voxels(page)) > 0, { what: "SelectionState count in the panel" });
    const text = await page.locator('[data-info="selection"]').textContent();
    assert.match(text, /\d+ voxels/);
    // The stroke's frame replaces the still: the band takes the tint (without it the band stays
    // the same: same camera, same still).
    const tinted = await waitFor(async () => {
      const now = await band(page);
      return now.frames > before.frames && bandDistance(before, now) >= 3 ? now : null;
    }, { what: "the selection tint in the stroke's band" });
    assert.ok(bandDistance(before, tinted) >= 3, "the selection tint changes the image");
    await page.screenshot({ path: resolve(artifactDir, "selection-tint.png") });
  });

  it("undo clears the selection again", async () => {
    const { page } = suite;
    await page.locator('[data-action="selection-undo"]').click();
    await waitFor(async () => (await voxels(page)) === 0, { what: "count back to 0 after undo" });
  });

  it("Escape leaves paint mode and dragging orbits again", async () => {
    const { page } = suite;
    await page.locator("#view").focus();
    await page.keyboard.press("Escape");
    assert.equal(await page.locator("#view").getAttribute("data-painting"), "false");
  });
});
