// The set-up most e2e suites share: a server, a browser page showing its first non-blank frame,
// and (optionally) a temporary data root the server lists; all stopped and removed afterwards.
import { mkdirSync, mkdtempSync, rmSync } from "node:fs";
import { tmpdir } from "node:os";
import { join } from "node:path";
import { after, before } from "node:test";
import { launchBrowser } from "./browser.mjs";
import { waitForChange, waitForNonblankFrame, waitForQuiet } from "./canvas.mjs";
import { artifactDir, startServer } from "./server.mjs";

export const control = (name) => `[data-control="${name}"]`;

// Registers the suite's before/after hooks (call it inside describe). `dataRoot(root)`, when
// given, fills a fresh temporary folder that the server gets as --data-root. The returned object's
// fields are set once the before hook ran: { server, browser, page, root }.
export function useWorkbench({ width = 1000, height = 640, demoSize, extraArgs = [], dataRoot } = {}) {
  const suite = { server: undefined, browser: undefined, page: undefined, root: undefined };
  before(async () => {
    mkdirSync(artifactDir, { recursive: true });
    const args = [...extraArgs];
    if (dataRoot) {
      suite.root = mkdtempSync(join(tmpdir(), "fluocast-e2e-root-"));
      await dataRoot(suite.root);
      args.push("--data-root", suite.root);
    }
    suite.server = await startServer({ extraArgs: args, ...(demoSize ? { demoSize } : {}) });
    suite.browser = await launchBrowser({ width, height });
    suite.page = suite.browser.page;
    await suite.page.goto(`${suite.server.url}/`);
    await waitForNonblankFrame(suite.page);
  });
  after(async () => {
    await suite.browser?.close();
    await suite.server?.stop();
    if (suite.root) rmSync(suite.root, { recursive: true, force: true });
  });
  return suite;
}

// Runs `act(page)`, then waits for a frame that differs from the settled image before it by at
// least `minDistance`; returns the image before and the first changed one.
export async function expectImageChange(page, what, act, minDistance = 1) {
  const before = await waitForQuiet(page);
  await act(page);
  const changed = await waitForChange(page, before, { minDistance }).catch((e) => {
    throw new Error(`${what}: ${e.message}`);
  });
  return { before, changed };
}
