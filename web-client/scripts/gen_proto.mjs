// Generates src/generated/fluocast.{js,d.ts} from ../protocol/fluocast/v1/fluocast.proto with
// protobufjs-cli (static ES module + TypeScript declarations). The output is git-ignored.
import { mkdirSync } from "node:fs";
import { dirname, resolve } from "node:path";
import { fileURLToPath } from "node:url";
import { pbjs, pbts } from "protobufjs-cli";

const here = dirname(fileURLToPath(import.meta.url));
const proto = resolve(here, "../../protocol/fluocast/v1/fluocast.proto");
const outDir = resolve(here, "../src/generated");
const js = resolve(outDir, "fluocast.js");
const dts = resolve(outDir, "fluocast.d.ts");

function run(tool, args) {
  return new Promise((ok, fail) => {
    tool.main(args, (err) => (err ? fail(err) : ok()));
  });
}

mkdirSync(outDir, { recursive: true });
// --force-number: uint64 fields are typed `number` (sequence numbers stay far below 2^53).
await run(pbjs, [
  "--target", "static-module", "--wrap", "es6", "--force-number",
  "--no-delimited", "--no-verify", "--no-convert", "--no-service",
  "--out", js, proto,
]);
await run(pbts, ["--no-comments", "--out", dts, js]);
console.log(`generated ${js} and ${dts}`);
