// Starts the real fluocast server for a test: `fluocast serve --demo --port 0 --bind 127.0.0.1`,
// waits for its "fluocast listening on http://…" line, and always kills it in stop().
import { spawn } from "node:child_process";
import { existsSync } from "node:fs";
import { dirname, resolve } from "node:path";
import { fileURLToPath } from "node:url";

const here = dirname(fileURLToPath(import.meta.url));
export const repoRoot = resolve(here, "../../..");
export const serverBinary = process.env.FLUOCAST_BIN ?? resolve(repoRoot, "build/bin/fluocast");
export const webRoot = process.env.FLUOCAST_WEB_ROOT ?? resolve(repoRoot, "web-client/dist");
export const artifactDir = process.env.FLUOCAST_E2E_OUT ?? resolve(repoRoot, "build/e2e");

const kListening = /fluocast listening on (http:\/\/[^\s]+)/;
const kStartTimeoutMs = 60_000;
const kMaxLogChars = 64 * 1024;

// Options the binary accepts, read from `--help`, so the tests use a reduced demo volume where
// the server offers one and still run against a server that does not.
async function helpText() {
  return (await runForText(["serve", "--help"])) + (await runForText(["--help"]));
}

function runForText(args) {
  return new Promise((ok) => {
    const child = spawn(serverBinary, args, { stdio: ["ignore", "pipe", "pipe"] });
    let text = "";
    child.stdout.on("data", (d) => (text += d));
    child.stderr.on("data", (d) => (text += d));
    const timer = setTimeout(() => child.kill("SIGKILL"), 10_000);
    child.on("close", () => {
      clearTimeout(timer);
      ok(text);
    });
    child.on("error", () => ok(""));
  });
}

// demoSize: "XxYxZ" for servers with --demo-size (small by default: llvmpipe is slow).
export async function startServer({ extraArgs = [], demoSize = process.env.FLUOCAST_E2E_DEMO_SIZE ?? "64x64x16" } = {}) {
  if (!existsSync(serverBinary)) throw new Error(`server binary missing: ${serverBinary} (build first)`);
  if (!existsSync(resolve(webRoot, "index.html"))) throw new Error(`web client not built: ${webRoot}`);
  const help = await helpText();
  const args = ["serve", "--demo", "--port", "0", "--bind", "127.0.0.1", "--web-root", webRoot];
  // A smaller demo keeps llvmpipe frames fast on a shared 2-core machine.
  if (help.includes("--demo-size") && demoSize) args.push("--demo-size", demoSize);
  args.push(...extraArgs);
  const child = spawn(serverBinary, args, { stdio: ["ignore", "pipe", "pipe"], env: { ...process.env } });
  let log = "";
  const append = (d) => {
    log = (log + d).slice(-kMaxLogChars);
  };
  const url = await new Promise((ok, fail) => {
    const timer = setTimeout(() => fail(new Error(`server did not report listening within ${kStartTimeoutMs} ms:\n${log}`)), kStartTimeoutMs);
    const onData = (d) => {
      append(d);
      const m = kListening.exec(log);
      if (m) {
        clearTimeout(timer);
        ok(m[1]);
      }
    };
    child.stdout.on("data", onData);
    child.stderr.on("data", onData);
    child.on("error", (e) => {
      clearTimeout(timer);
      fail(e);
    });
    child.on("exit", (code, signal) => {
      clearTimeout(timer);
      fail(new Error(`server exited early (code ${code}, signal ${signal}):\n${log}`));
    });
  });
  child.removeAllListeners("exit");
  child.stdout.on("data", append);
  child.stderr.on("data", append);
  const stop = async () => {
    if (child.exitCode !== null || child.signalCode !== null) return;
    const exited = new Promise((ok) => child.once("exit", ok));
    child.kill("SIGTERM");
    const timer = setTimeout(() => child.kill("SIGKILL"), 5_000);
    await exited;
    clearTimeout(timer);
  };
  // A crashed or interrupted test run must not leave the server behind.
  const killOnExit = () => child.kill("SIGKILL");
  process.once("exit", killOnExit);
  return {
    url: url.replace(/\/$/, ""),
    log: () => log,
    stop: async () => {
      process.removeListener("exit", killOnExit);
      await stop();
    },
  };
}
