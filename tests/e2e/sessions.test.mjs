// Issue #5 end to end: an owner page, a second page and a viewer page on one session. The viewer
// cannot change anything; the owner hands control to the second page, which can then turn the
// shared view; the second page looks around on its own (its camera turns, the others' do not)
// and follows again.
import assert from "node:assert/strict";
import { mkdirSync } from "node:fs";
import { resolve } from "node:path";
import { after, before, describe, it } from "node:test";
import { launchBrowser } from "./lib/browser.mjs";
import { sampleCanvas, signatureDistance, waitFor, waitForChange, waitForNonblankFrame, waitForQuiet } from "./lib/canvas.mjs";
import { artifactDir, startServer } from "./lib/server.mjs";

async function drag(page) {
  const box = await page.locator("#view").boundingBox();
  assert.ok(box);
  const cx = box.x + box.width / 2;
  const cy = box.y + box.height / 2;
  await page.mouse.move(cx, cy);
  await page.mouse.down();
  for (let i = 1; i <= 10; ++i) await page.mouse.move(cx + i * 18, cy + i * 4);
  await page.mouse.up();
}

// Drags and then gives the stream time to show any effect; returns the settled image.
async function dragAndSettle(page, others) {
  await drag(page);
  await new Promise((r) => setTimeout(r, 1500));
  for (const p of others) await waitForQuiet(p);
  return waitForQuiet(page);
}

async function selfId(page) {
  return waitFor(() => page.locator('[data-info="presence"] [data-self="true"]').getAttribute("data-client-id", { timeout: 1000 }).catch(() => null), {
    what: "this page's entry in the presence list",
  });
}

describe("shared session roles, hand-over and independent views", { timeout: 600_000 }, () => {
  let server;
  let browser;

  before(async () => {
    mkdirSync(artifactDir, { recursive: true });
    server = await startServer();
    // At least 900 px wide: narrower windows start with the panel (and its buttons) hidden.
    browser = await launchBrowser({ width: 960, height: 420 });
  });

  after(async () => {
    await browser?.close();
    await server?.stop();
  });

  it("viewer, hand-over and follow / look around", async () => {
    const owner = browser.page;
    await owner.goto(`${server.url}/`);
    await waitForNonblankFrame(owner);
    const ownerUrl = new URL(await waitFor(async () => (new URL(owner.url()).searchParams.get("token") ? owner.url() : null), { what: "session in the URL" }));
    const sessionId = ownerUrl.searchParams.get("session");
    const links = await (await fetch(`${server.url}/api/sessions/${sessionId}/links`, {
      headers: { Authorization: `Bearer ${ownerUrl.searchParams.get("token")}` },
    })).json();

    const second = await browser.context.newPage();
    const viewer = await browser.context.newPage();
    await second.goto(links.viewer);  // a viewer until the owner hands over control
    await viewer.goto(links.viewer);
    for (const p of [second, viewer]) await waitForNonblankFrame(p);
    const pages = [owner, second, viewer];
    const secondId = await selfId(second);
    await waitFor(async () => (await owner.locator(`[data-info="presence"] li`).count()) === 3 || null, { what: "three in the owner's list" });

    // The viewer cannot change anything: its controls are disabled and a drag changes no image.
    assert.equal(await viewer.locator('[data-panel="render"]').evaluate((n) => n.closest("fieldset")?.disabled ?? false), true);
    assert.equal(await viewer.locator('[data-control="take-control"]').isHidden(), true);
    const before = await Promise.all(pages.map((p) => waitForQuiet(p)));
    const afterViewerDrag = await dragAndSettle(viewer, [owner, second]);
    assert.ok(signatureDistance(before[2], afterViewerDrag) < 1, "the viewer's drag changed its image");
    assert.ok(signatureDistance(before[0], await sampleCanvas(owner)) < 1, "the viewer's drag changed the owner's image");

    // Hand-over: the owner gives the second page control; its drag turns everyone's view.
    await owner.locator(`[data-control="grant-${secondId}"]`).click();
    await waitFor(async () => (await second.locator('[data-self="true"]').getAttribute("data-role")) === "controller" || null, { what: "the second page to become a controller" });
    const ownerBefore = await waitForQuiet(owner);
    await drag(second);
    const ownerTurned = await waitForChange(owner, ownerBefore, { minDistance: 2 });
    assert.ok(signatureDistance(ownerBefore, ownerTurned) >= 2);
    const shared = await Promise.all(pages.map((p) => waitForQuiet(p)));
    assert.ok(signatureDistance(shared[0], shared[2]) < 3, "the viewer sees the shared view");

    // Independent: the second page looks around on its own; its image turns, the others' do not.
    await second.locator('[data-control="follow-independent"]').check();
    await waitFor(async () => (await owner.locator(`[data-client-id="${secondId}"]`).getAttribute("data-independent")) === "true" || null, { what: "the owner to see the second page look around" });
    const ownBefore = await waitForQuiet(second);
    await drag(second);
    const ownTurned = await waitForChange(second, ownBefore, { minDistance: 2 });
    assert.ok(signatureDistance(ownBefore, ownTurned) >= 2);
    await new Promise((r) => setTimeout(r, 1500));
    const othersAfter = await Promise.all([waitForQuiet(owner), waitForQuiet(viewer)]);
    // A turn changes the image by >= 2 (see above); the shared view may be re-rendered meanwhile
    // (the independent client's size stops counting for it), which differs by less.
    const ownerMoved = signatureDistance(shared[0], othersAfter[0]);
    const viewerMoved = signatureDistance(shared[2], othersAfter[1]);
    assert.ok(ownerMoved < 2, `the independent camera moved the owner's view (${ownerMoved.toFixed(2)})`);
    assert.ok(viewerMoved < 2, `the independent camera moved the viewer's view (${viewerMoved.toFixed(2)})`);
    await second.screenshot({ path: resolve(artifactDir, "sessions-independent.png") });

    // Following again shows the shared view.
    await second.locator('[data-control="follow-follow"]').check();
    const rejoined = await waitFor(async () => {
      const s = await waitForQuiet(second);
      return signatureDistance(s, othersAfter[0]) < 3 ? s : null;
    }, { what: "the second page to show the shared view again" });
    assert.ok(rejoined);
    assert.deepEqual(browser.problems.filter((p) => !p.includes("favicon")), []);
  });
});
