// Issue #4 end to end: several views in one session (layout, input to the view under the pointer,
// per-view parameters, camera sync) and the render panel's controls (clip plane rotation, align to
// view, one slice, channel 2D tone, view equalization, channel groups) each change the streamed
// image as they should.
import assert from "node:assert/strict";
import { resolve } from "node:path";
import { describe, it } from "node:test";
import { sampleCanvas, waitFor, waitForQuiet } from "./lib/canvas.mjs";
import { artifactDir } from "./lib/server.mjs";
import { control, expectImageChange as expectChange, useWorkbench } from "./lib/workbench.mjs";
const kGrid = 48; // sampleCanvas's grid

// Mean signature distance inside one quadrant (0 upper left, 1 upper right, 2 lower left, 3 lower right).
function quadrantDistance(a, b, quadrant) {
  const half = kGrid / 2;
  const x0 = (quadrant % 2) * half;
  const y0 = Math.floor(quadrant / 2) * half;
  let d = 0;
  for (let gy = y0 + 1; gy < y0 + half - 1; ++gy) {
    for (let gx = x0 + 1; gx < x0 + half - 1; ++gx) d += Math.abs(a.signature[gy * kGrid + gx] - b.signature[gy * kGrid + gx]);
  }
  return d / ((half - 2) * (half - 2));
}

describe("render controls and several views", { timeout: 600_000 }, () => {
  const suite = useWorkbench({ width: 1000, height: 640 });

  // The settled image after the change too: the quadrant checks compare whole settled views.
  async function expectImageChange(what, act, minDistance) {
    const { before, changed } = await expectChange(suite.page, what, act, minDistance);
    return { before, after: await waitForQuiet(suite.page), changed };
  }

  async function enter(page, name, value) {
    const entry = page.locator(control(`${name}-value`));
    await entry.fill(String(value));
    await entry.press("Enter");
  }

  // A drag inside the canvas starting at fractions (fx, fy) of its size.
  async function drag(page, fx, fy, dxPx) {
    const box = await page.locator("#view").boundingBox();
    const x = box.x + box.width * fx;
    const y = box.y + box.height * fy;
    await page.mouse.move(x, y);
    await page.mouse.down();
    for (let i = 1; i <= 5; ++i) await page.mouse.move(x + (dxPx * i) / 5, y);
    await page.mouse.up();
  }

  it("a 2 x 2 layout tiles four views into the frame", async () => {
    const { page } = suite;
    await expectImageChange("quad layout", (p) => p.locator(control("view-layout-quad")).check());
    await waitFor(async () => (await page.locator(".view-tile").count()) === 4, { what: "four tile outlines" });
    await page.screenshot({ path: resolve(artifactDir, "render-quad.png") });
  });

  it("a drag moves only the view under the pointer, and panel edits go to that view", async () => {
    const { page } = suite;
    const orbitLowerRight = await expectImageChange("orbiting view 4", (p) => drag(p, 0.75, 0.75, 120));
    assert.ok(quadrantDistance(orbitLowerRight.before, orbitLowerRight.after, 3) > 1, "view 4 moved");
    for (const q of [0, 1, 2]) {
      assert.ok(quadrantDistance(orbitLowerRight.before, orbitLowerRight.after, q) < 0.5, `view ${q + 1} stayed`);
    }
    assert.match(await page.locator('[data-info="active-view"]').innerText(), /view 4 of 4/);
    assert.equal(await page.locator('.view-tile[data-view="3"]').getAttribute("class"), "view-tile active");
    const mip = await expectImageChange("MIP in view 4", (p) => p.locator(control("mode-mip")).check());
    assert.ok(quadrantDistance(mip.before, mip.after, 3) > 1, "view 4 turned MIP");
    assert.ok(quadrantDistance(mip.before, mip.after, 0) < 0.5, "view 1 kept its mode");
    // Pressing in view 1 makes it the active one again: the panel shows its DVR mode.
    await drag(page, 0.25, 0.25, 0);
    await waitFor(async () => page.locator(control("mode-dvr")).isChecked(), { what: "view 1's mode in the panel" });
  });

  it("with camera sync one drag moves every view", async () => {
    const { page } = suite;
    await expectImageChange("camera sync on", (p) => p.locator(control("camera-sync")).check());
    const synced = await expectImageChange("orbiting synced views", (p) => drag(p, 0.25, 0.25, 120));
    for (const q of [0, 1, 2, 3]) assert.ok(quadrantDistance(synced.before, synced.after, q) > 0.5, `view ${q + 1} moved`);
    await page.locator(control("camera-sync")).uncheck();
    await expectImageChange("one view again", (p) => p.locator(control("view-layout-single")).check());
    await waitFor(async () => (await page.locator(".view-tile").count()) === 0, { what: "no tile outlines" });
  });

  it("clip plane rotation, align to view and one-slice mode change the image", async () => {
    const { page } = suite;
    await enter(page, "clip-x-high", 0.6);
    await expectImageChange("rotating the plane set 40° about z", (p) => enter(p, "clip-rotate-z", 40));
    assert.equal(Number(await page.locator(control("clip-rotate-z-value")).inputValue()), 40);
    await drag(page, 0.5, 0.5, 80);
    await expectImageChange("aligning the planes to the view", (p) => p.locator(control("clip-align-view")).click());
    await expectImageChange("one slice", (p) => p.locator(control("clip-one-slice")).check());
    await expectImageChange("another slice", (p) => enter(p, "clip-slice-index", 2));
    await expectImageChange("no clipping", (p) => p.locator(control("clip-reset")).click());
    assert.equal(await page.locator(control("clip-one-slice")).isChecked(), false);
  });

  it("channel 2D tone, view equalization and groups change the image", async () => {
    const { page } = suite;
    await expectImageChange("composite mix", (p) => p.locator(control("channel-mix-composite")).check());
    await page.locator(control("channel-0-select")).click();
    await expectImageChange("channel 2D gamma", (p) => enter(p, "channel-tone-gamma", 3));
    await expectImageChange("view equalization", (p) => enter(p, "view-equalization", 1));
    // A group of channels 1 and 2 (one channel with the identity tone looks the same).
    await page.locator(control("group-add")).click();
    await page.locator(control("group-0-channel-1")).waitFor();
    await page.locator(control("group-0-channel-1")).check();
    await waitFor(async () => page.locator(control("group-0-channel-1")).isChecked(), { what: "channel 2 in the group" });
    await expectImageChange("group tone", async (p) => {
      const gamma = p.locator(control("group-0-tone-gamma"));
      await gamma.fill("3");
      await gamma.press("Enter");
    });
    await page.locator(control("group-0-sync")).click();
    await page.locator(control("group-0-sync-all")).check();
    await waitFor(async () => (await page.locator(control("group-0-sync-all")).isChecked()) === true, { what: "sync echoed" });
    await page.screenshot({ path: resolve(artifactDir, "render-groups.png") });
    assert.deepEqual(suite.browser.problems, []);
    assert.ok((await sampleCanvas(page)).nonblankFraction > 0.01);
  });
});
