// Vite build of the browser client. `npm run build` writes dist/, which `fluocast serve` serves.
// `npm run dev` proxies /ws and /healthz to a server on FLUOCAST_DEV_SERVER (default 127.0.0.1:8080).
import { defineConfig } from "vitest/config";

const devServer = process.env["FLUOCAST_DEV_SERVER"] ?? "127.0.0.1:8080";

export default defineConfig({
  base: "/",
  build: {
    outDir: "dist",
    emptyOutDir: true,
    target: "es2022",
    sourcemap: true,
    chunkSizeWarningLimit: 600,
  },
  server: {
    proxy: {
      "/ws": { target: `ws://${devServer}`, ws: true },
      "/healthz": { target: `http://${devServer}` },
    },
  },
  test: {
    environment: "node",
    include: ["src/**/*.spec.ts"],
  },
});
