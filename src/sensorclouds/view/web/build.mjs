// Bundles the viewer page for the server to embed: node build.mjs OUT_DIR, run in the folder
// that holds node_modules (the build's copy of this package). Writes OUT_DIR/index.html,
// OUT_DIR/app.js (three.js and the Foxglove client bundled in: nothing comes from a CDN) and
// OUT_DIR/schemas/foxglove.*.json (Foxglove's published JSON schemas, from @foxglove/schemas).
import { createRequire } from "node:module";
import fs from "node:fs";
import path from "node:path";
import { fileURLToPath } from "node:url";

const here = path.dirname(fileURLToPath(import.meta.url));
const out = process.argv[2];
if (!out) {
  console.error("usage: node build.mjs OUT_DIR (in the folder holding node_modules)");
  process.exit(2);
}
const modules = path.join(process.cwd(), "node_modules");
const require = createRequire(path.join(process.cwd(), "package.json"));
const esbuild = require("esbuild");
const schemas = require("@foxglove/schemas/jsonschema");

fs.mkdirSync(path.join(out, "schemas"), { recursive: true });
await esbuild.build({
  entryPoints: [path.join(here, "main.js")],
  bundle: true,
  minify: true,
  format: "esm",
  target: "es2020",
  nodePaths: [modules],
  outfile: path.join(out, "app.js"),
  logLevel: "warning",
});
fs.copyFileSync(path.join(here, "index.html"), path.join(out, "index.html"));
for (const name of ["PointCloud", "SceneUpdate", "FrameTransforms"]) {
  const schema = schemas[name];
  if (!schema) throw new Error(`@foxglove/schemas has no ${name}`);
  fs.writeFileSync(path.join(out, "schemas", `foxglove.${name}.json`), JSON.stringify(schema));
}
