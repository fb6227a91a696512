// Bundles the replay page (src/main.js with three.js, urdf-loader and @mcap/core) into OUT_DIR:
//   node viewer/build.mjs OUT_DIR      → OUT_DIR/index.html, OUT_DIR/app.js
// The C++ build runs this (viewer/CMakeLists.txt) when viewer/node_modules is installed (npm ci).
import { build } from "esbuild";
import { copyFileSync, mkdirSync } from "node:fs";
import { dirname, join } from "node:path";
import { fileURLToPath } from "node:url";

const here = dirname(fileURLToPath(import.meta.url));
const out = process.argv[2];
if (!out) {
  console.error("usage: node build.mjs OUT_DIR");
  process.exit(2);
}
mkdirSync(out, { recursive: true });
await build({
  entryPoints: [join(here, "src", "main.js")],
  bundle: true,
  format: "iife",
  target: "es2020",
  minify: true,
  sourcemap: false,
  logLevel: "warning",
  outfile: join(out, "app.js"),
});
copyFileSync(join(here, "src", "index.html"), join(out, "index.html"));
