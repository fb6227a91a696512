// Writes the Foxglove JSON schemas hcm's recordings use (from the pinned @foxglove/schemas) into
// report/schemas/, where the C++ build embeds them. Run after updating @foxglove/schemas:
//   node viewer/export-schemas.mjs
// tests/viewer/mcap_readback.test.mjs checks the embedded copies still equal the package's.
import { writeFileSync } from "node:fs";
import { createRequire } from "node:module";
import { dirname, join } from "node:path";
import { fileURLToPath } from "node:url";

const require = createRequire(import.meta.url);
const schemas = require("@foxglove/schemas/jsonschema");
export const kUsed = ["SceneUpdate", "FrameTransforms", "RawImage", "CameraCalibration", "ImageAnnotations",
  "PointCloud", "Log", "PoseInFrame", "JointStates"];
const out = join(dirname(fileURLToPath(import.meta.url)), "..", "report", "schemas");
if (process.argv[1] === fileURLToPath(import.meta.url)) {
  for (const name of kUsed) writeFileSync(join(out, `foxglove.${name}.json`), JSON.stringify(schemas[name]) + "\n");
  const pkg = require("@foxglove/schemas/package.json");
  writeFileSync(join(out, "README.md"), `# Foxglove message schemas\n\nJSON schemas of ${pkg.name} ${pkg.version} ` +
    `(npm; licence: ${pkg.license}, by Foxglove), written by viewer/export-schemas.mjs. The C++ build embeds ` +
    `them in every MCAP recording (report/src/foxglove_schemas.cpp.in), so Foxglove shows the channels with its ` +
    `built-in panels.\n`);
}
