// The README picture: the demo at 1280×800 with the workbench panel, in MIP from an oblique
// view, saved as build/e2e/fluocast-1280x800.png (copied to docs/screenshot.png by hand when the
// look changes).
import assert from "node:assert/strict";
import { mkdirSync } from "node:fs";
import { resolve } from "node:path";
import { after, before, describe, it } from "node:test";
import { launchBrowser } from "./lib/browser.mjs";
import { waitForChange, waitForNonblankFrame, waitForQuiet } from "./lib/canvas.mjs";
import { artifactDir, startServer } from "./lib/server.mjs";

describe("README screenshot", { timeout: 600_000 }, () => {
  let server;
  let browser;

  before(async () => {
    mkdirSync(artifactDir, { recursive: true });
    // 128×128×32: the full 256×256×64 demo can take minutes per frame on a busy llvmpipe machine.
    server = await startServer({ demoSize: process.env.FLUOCAST_E2E_SCREENSHOT_DEMO_SIZE ?? "128x128x32" });
    browser = await launchBrowser({ width: 1280, height: 800 });
  });

  after(async () => {
    await browser?.close();
    await server?.stop();
  });

  it("renders the demo at 1280×800", async () => {
    const { page } = browser;
    await page.goto(`${server.url}/`);
    await waitForNonblankFrame(page);
    const settled = await waitForQuiet(page);
    // MIP (m) from a slightly oblique angle shows all three channels clearly.
    await page.locator("#view").focus();
    await page.keyboard.press("m");
    for (let i = 0; i < 3; ++i) await page.keyboard.press("ArrowDown");
    for (let i = 0; i < 2; ++i) await page.keyboard.press("ArrowRight");
    await waitForChange(page, settled);
    const still = await waitForQuiet(page, { quietMs: 800 });
    assert.ok(still.nonblankFraction > 0.02, `content in the picture (${still.nonblankFraction})`);
    await page.screenshot({ path: resolve(artifactDir, "fluocast-1280x800.png") });
  });
});
