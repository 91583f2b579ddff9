// dist/emulated_headset.js: iwer's emulated Quest 3, installed as navigator.xr before the page
// under test runs (the tests add it to a copy of the page; the served page never has it).
import { build } from "esbuild";

await build({
  entryPoints: ["src/emulated_headset.js"],
  bundle: true,
  format: "esm",
  target: "es2020",
  outfile: "dist/emulated_headset.js",
  logLevel: "warning",
});
