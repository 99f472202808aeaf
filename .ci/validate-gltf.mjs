// Runs the Khronos glTF validator on each file given; exits 1 if any has an
// error. Usage: node validate-gltf.mjs VALIDATOR_DIR FILE.glb FILE.gltf ...
// (VALIDATOR_DIR is where `npm install gltf-validator` put node_modules.)
import { createRequire } from "node:module";
import fs from "node:fs";
import path from "node:path";

const [dir, ...files] = process.argv.slice(2);
const require = createRequire(path.resolve(dir, "package.json"));
const validator = require("gltf-validator");

let failed = false;
for (const file of files) {
  const report = await validator.validateBytes(new Uint8Array(fs.readFileSync(file)), {
    uri: path.basename(file),
    maxIssues: 0,
    writeTimestamp: false,
    externalResourceFunction: (uri) =>
      fs.promises.readFile(path.resolve(path.dirname(file), decodeURIComponent(uri))),
  });
  const i = report.issues;
  console.log(
    `${file}: ${i.numErrors} errors, ${i.numWarnings} warnings, ${i.numInfos} infos, ${i.numHints} hints (gltf-validator ${report.validatorVersion})`
  );
  for (const m of i.messages) {
    const severity = ["error", "warning", "info", "hint"][m.severity];
    console.log(`  ${severity} ${m.code} ${m.pointer ?? ""}: ${m.message}`);
  }
  if (i.numErrors > 0) failed = true;
}
process.exit(failed ? 1 : 0);
