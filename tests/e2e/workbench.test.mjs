// Issue #7 end to end: each workbench panel's main control changes the server's scene and the
// streamed image; the scene survives a reload (it lives on the server, not in the page); the main
// layouts are saved as screenshots.
import assert from "node:assert/strict";
import { resolve } from "node:path";
import { describe, it } from "node:test";
import { waitForNonblankFrame, waitForQuiet } from "./lib/canvas.mjs";
import { artifactDir } from "./lib/server.mjs";
import { control, expectImageChange as expectChange, useWorkbench } from "./lib/workbench.mjs";

describe("workbench panels", { timeout: 900_000 }, () => {
  const suite = useWorkbench({ width: 1000, height: 640 });

  // Runs `act`, then expects a new frame that differs from the settled image before it.
  const expectImageChange = (what, act, minDistance) => expectChange(suite.page, what, act, minDistance);

  it("lists the demo dataset and its channels", async () => {
    const { page } = suite;
    await page.locator('[data-info="dataset"]').getByText("voxels").waitFor();
    const rows = await page.locator(".channel-row").count();
    assert.ok(rows >= 1, `channel rows: ${rows}`);
    await page.screenshot({ path: resolve(artifactDir, "workbench-layout.png") });
  });

  it("channel visibility hides and shows a channel", async () => {
    await expectImageChange("hiding channel 1", (p) => p.locator(control("channel-0-visible")).uncheck());
    await expectImageChange("showing channel 1", (p) => p.locator(control("channel-0-visible")).check());
  });

  it("channel colour recolours the image", async () => {
    await expectImageChange("recolouring channel 1", (p) => p.locator(control("channel-0-color")).fill("#ff00ff"));
  });

  it("transfer-function sliders change the image (pointer-free: value entry and keyboard)", async () => {
    const { page } = suite;
    await page.locator(control("channel-0-select")).click();
    await expectImageChange("raising gamma", (p) => p.locator(control("channel-gamma")).fill("2.5"));
    await expectImageChange("raising the low threshold", async (p) => {
      const entry = p.locator(control("channel-lowThreshold-value"));
      await entry.fill("0.3");
      await entry.press("Enter");
    });
    await expectImageChange("lowering opacity by keyboard", async (p) => {
      await p.locator(control("channel-alpha")).focus();
      for (let i = 0; i < 40; ++i) await p.keyboard.press("ArrowLeft");
    });
    // Boundary extraction's high and max ends (SPEC §2.3): b_high != b_max brightens edges.
    await expectImageChange("boundary high", async (p) => {
      const entry = p.locator(control("channel-boundaryHigh-value"));
      await entry.fill("0.2");
      await entry.press("Enter");
    });
    // Boundary max = boundary high is the identity again (the image change is not waited for, to
    // keep the suite short): the reload test below reads both back from the server's scene.
    for (const [name, value] of [["channel-boundaryMax-value", "0.2"], ["channel-offsetHigh-value", "0.5"]]) {
      const entry = page.locator(control(name));
      await entry.fill(value);
      await entry.press("Enter");
    }
  });

  it("render mode switches between DVR and MIP", async () => {
    await expectImageChange("MIP", (p) => p.locator(control("mode-mip")).check());
  });

  it("standard views and projection move the camera", async () => {
    await expectImageChange("front view", (p) => p.locator(control("view-front")).click());
    await expectImageChange("perspective", (p) => p.locator(control("projection-perspective")).check());
    await expectImageChange("top view (keyboard 1)", async (p) => {
      await p.locator("#view").focus();
      await p.keyboard.press("1");
    });
  });

  it("background colour changes the image", async () => {
    await expectImageChange("background", (p) => p.locator(control("background")).fill("#203040"));
  });

  it("colormap, view tone and clipping change the image (issue #4 controls end to end)", async () => {
    const { page } = suite;
    // The view is in MIP mode here (render-mode test above), where the colormap applies.
    await expectImageChange("hot colormap", (p) => p.locator(control("colormap-hot")).check());
    await expectImageChange("view gamma", async (p) => {
      const entry = p.locator(control("tone-gamma-value"));
      await entry.fill("2");
      await entry.press("Enter");
    });
    await expectImageChange("clipping x to the lower half", async (p) => {
      const entry = p.locator(control("clip-x-high-value"));
      await entry.fill("0.5");
      await entry.press("Enter");
    });
    assert.equal(Number(await page.locator(control("clip-x-high-value")).inputValue()), 0.5);
    await expectImageChange("colormap off", (p) => p.locator(control("colormap-none")).check());
  });

  it("the scene lives on the server: a reload shows the edited state", async () => {
    const { page } = suite;
    await waitForQuiet(page);
    await page.reload();
    await waitForNonblankFrame(page);
    await page.locator(control("mode-mip")).waitFor();
    assert.equal(await page.locator(control("mode-mip")).isChecked(), true, "MIP survives reload");
    assert.equal(await page.locator(control("projection-perspective")).isChecked(), true, "perspective survives reload");
    const gamma = Number(await page.locator(control("channel-gamma-value")).inputValue());
    assert.ok(Math.abs(gamma - 2.5) < 0.01, `gamma after reload: ${gamma}`);
    // The boundary and saturation edits are the server's scene too.
    for (const [name, value] of [["channel-boundaryHigh-value", 0.2], ["channel-boundaryMax-value", 0.2], ["channel-offsetHigh-value", 0.5]]) {
      const shown = Number(await page.locator(control(name)).inputValue());
      assert.ok(Math.abs(shown - value) < 0.001, `${name} after reload: ${shown}`);
    }
  });

  it("reset channel restores the transfer-function defaults", async () => {
    const { page } = suite;
    await expectImageChange("resetting channel 1", (p) => p.locator(control("channel-reset")).click());
    assert.equal(Number(await page.locator(control("channel-gamma-value")).inputValue()), 1);
    assert.equal(Number(await page.locator(control("channel-lowThreshold-value")).inputValue()), 0);
    assert.equal(Number(await page.locator(control("channel-boundaryHigh-value")).inputValue()), 0.5);
  });

  it("saves the layouts: panel hidden and help card", async () => {
    const { page } = suite;
    await page.locator("#view").focus();
    await page.keyboard.press("p");
    await waitForQuiet(page);
    await page.screenshot({ path: resolve(artifactDir, "workbench-fullview.png") });
    await page.keyboard.press("p");
    await page.keyboard.press("?");
    assert.equal(await page.locator("#help").isVisible(), true);
    await page.screenshot({ path: resolve(artifactDir, "workbench-help.png") });
    await page.keyboard.press("Escape");
    assert.equal(await page.locator("#help").isVisible(), false);
    assert.deepEqual(suite.browser.problems, []);
  });
});
