// Builds the page vr_sync serves: dist/index.html and dist/viewer.js (three.js bundled in,
// nothing fetched from a CDN at run time). `npm run build`; the setup step runs it.
import { build } from "esbuild";
import { copyFileSync, mkdirSync, rmSync } from "node:fs";

rmSync("dist", { recursive: true, force: true });
mkdirSync("dist");
await build({
  entryPoints: ["src/viewer.js"],
  bundle: true,
  format: "esm",
  target: "es2020",
  minify: true,
  sourcemap: false,
  outfile: "dist/viewer.js",
  logLevel: "warning",
});
copyFileSync("index.html", "dist/index.html");
