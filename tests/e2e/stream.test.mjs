// Issue #2 end to end: the built client, served by the real server, shows streamed frames,
// orbits on drag, keeps the session in the URL, and rejoins it on reload.
import assert from "node:assert/strict";
import { mkdirSync } from "node:fs";
import { resolve } from "node:path";
import { after, before, describe, it } from "node:test";
import { launchBrowser } from "./lib/browser.mjs";
import { sampleCanvas, signatureDistance, waitFor, waitForChange, waitForNonblankFrame, waitForQuiet } from "./lib/canvas.mjs";
import { artifactDir, startServer } from "./lib/server.mjs";

describe("streaming view", { timeout: 600_000 }, () => {
  let server;
  let browser;

  before(async () => {
    mkdirSync(artifactDir, { recursive: true });
    server = await startServer();
    browser = await launchBrowser({ width: 800, height: 500 });
  });

  after(async () => {
    await browser?.close();
    await server?.stop();
  });

  it("answers /healthz with status ok", async () => {
    const response = await fetch(`${server.url}/healthz`);
    assert.equal(response.status, 200);
    const body = await response.json();
    assert.equal(body.status, "ok");
  });

  it("shows a frame, orbits on drag, keeps and rejoins the session", async () => {
    const { page, problems } = browser;
    await page.goto(`${server.url}/`);
    const first = await waitForNonblankFrame(page);
    assert.ok(first.width > 100 && first.height > 100, `canvas buffer ${first.width}×${first.height}`);

    // The session is in the URL as soon as the server welcomed us.
    const url = new URL(await waitFor(async () => (new URL(page.url()).searchParams.get("token") ? page.url() : null), { what: "session in the URL" }));
    const sessionId = url.searchParams.get("session");
    assert.ok(sessionId, "URL has ?session=");
    assert.ok(url.searchParams.get("token"), "URL has &token=");

    // Drag across the canvas: the camera orbits and the image changes.
    const settled = await waitForQuiet(page);
    const box = await page.locator("#view").boundingBox();
    assert.ok(box);
    const cx = box.x + box.width / 2;
    const cy = box.y + box.height / 2;
    await page.mouse.move(cx, cy);
    await page.mouse.down();
    for (let i = 1; i <= 10; ++i) await page.mouse.move(cx + i * 20, cy + i * 6);
    await page.mouse.up();
    const turned = await waitForChange(page, settled, { minDistance: 2 });
    assert.ok(signatureDistance(settled, turned) >= 2);
    const afterDrag = await waitForQuiet(page);
    await page.screenshot({ path: resolve(artifactDir, "stream-after-drag.png") });

    // The overlay reports the stream.
    const quality = await page.locator("#quality").textContent();
    assert.match(quality ?? "", /fps/);
    assert.match(quality ?? "", /kB\/frame/);

    // Reload rejoins the same session and shows the orbited camera, not the initial one.
    await page.reload();
    const rejoined = await waitForNonblankFrame(page);
    const reloadedUrl = new URL(page.url());
    assert.equal(reloadedUrl.searchParams.get("session"), sessionId, "same session after reload");
    const settledAgain = await waitForQuiet(page);
    assert.ok(rejoined.frames >= 1);
    assert.ok(
      signatureDistance(settledAgain, afterDrag) < signatureDistance(settledAgain, settled) + 1e-9,
      "after reload the view matches the orbited camera better than the initial one",
    );
    await page.screenshot({ path: resolve(artifactDir, "stream-rejoined.png") });
    assert.deepEqual(problems.filter((p) => !p.includes("favicon")), []);
  });

  it("a link with unknown credentials starts a fresh session instead of failing", async () => {
    const { page } = browser;
    await page.goto(`${server.url}/?session=no-such-session&token=wrong&keep=1`);
    await waitForNonblankFrame(page);
    const url = new URL(
      await waitFor(async () => {
        const u = new URL(page.url());
        return u.searchParams.get("session") && u.searchParams.get("session") !== "no-such-session" ? page.url() : null;
      }, { what: "a new session in the URL" }),
    );
    assert.ok(url.searchParams.get("token"));
    assert.notEqual(url.searchParams.get("token"), "wrong");
    assert.equal(url.searchParams.get("keep"), "1", "other query parameters survive");
  });

  it("resizing the window makes the server render at the new size", async () => {
    const { page } = browser;
    await page.setViewportSize({ width: 700, height: 440 });
    const resized = await waitFor(
      async () => {
        const s = await sampleCanvas(page);
        const size = await page.locator("#view").evaluate((c) => ({ w: c.clientWidth, h: c.clientHeight }));
        return s.width === size.w && s.height === size.h ? s : null;
      },
      { what: "the canvas buffer to follow the window" },
    );
    const quality = await waitFor(
      async () => {
        const text = (await page.locator("#quality").textContent()) ?? "";
        return text.includes(`${resized.width}×${resized.height}`) ? text : null;
      },
      { what: `a ${resized.width}×${resized.height} frame` },
    );
    assert.ok(quality);
  });
});
