// Validates a glTF binary (.glb) or JSON (.gltf) with the Khronos glTF validator (npm
// gltf-validator, pinned in the root package.json): prints a one-line summary (errors, warnings,
// infos, hints) and then every message; exits 1 if the asset has any error, 2 on bad usage or
// when the validator cannot read the file at all.
//   node tests/motion/interop/validate_gltf.mjs FILE [--json REPORT.json]
import { readFile, writeFile } from 'node:fs/promises';
import path from 'node:path';
import { createRequire } from 'node:module';

const require = createRequire(import.meta.url);

const args = process.argv.slice(2);
let file = null;
let jsonOut = null;
for (let i = 0; i < args.length; ++i) {
  if (args[i] === '--json' && i + 1 < args.length) jsonOut = args[++i];
  else if (file === null && !args[i].startsWith('--')) file = args[i];
  else {
    console.error(`validate_gltf: unexpected argument ${args[i]}`);
    process.exit(2);
  }
}
if (file === null) {
  console.error('usage: node tests/motion/interop/validate_gltf.mjs FILE.glb [--json REPORT.json]');
  process.exit(2);
}

let validator;
try {
  validator = require('gltf-validator');
} catch (e) {
  console.error('validate_gltf: the npm package gltf-validator is not installed: run `npm ci` at ' +
                'the repository root (scripts/install-deps.sh does it)');
  process.exit(2);
}

let bytes;
try {
  bytes = new Uint8Array(await readFile(file));
} catch (e) {
  console.error(`validate_gltf: ${file}: ${e.message}`);
  process.exit(2);
}

const severityName = ['error', 'warning', 'info', 'hint'];
let report;
try {
  report = await validator.validateBytes(bytes, {
    uri: path.basename(file),
    maxIssues: 0,  // every message
    writeTimestamp: false,
    // A .glb carries its buffer; anything external is reported as missing rather than read.
    externalResourceFunction: (uri) => Promise.reject(new Error(`external resource ${uri}`)),
  });
} catch (e) {
  console.error(`validate_gltf: ${file}: the validator could not read the file: ${e}`);
  process.exit(2);
}

const issues = report.issues;
const info = report.info || {};
console.log(`${file}: glTF validator ${report.validatorVersion}: ${issues.numErrors} errors, ` +
            `${issues.numWarnings} warnings, ${issues.numInfos} infos, ${issues.numHints} hints` +
            ` (${info.animationCount ?? 0} animations, skins: ${info.hasSkins ? 'yes' : 'no'}, ` +
            `${info.totalVertexCount ?? 0} vertices, ${info.totalTriangleCount ?? 0} triangles)`);
for (const m of issues.messages) {
  console.log(`  ${severityName[m.severity] ?? m.severity} ${m.code} at ${m.pointer ?? m.offset ?? '-'}: ` +
              m.message);
}
if (jsonOut !== null) await writeFile(jsonOut, JSON.stringify(report, null, 2) + '\n');
process.exit(issues.numErrors > 0 ? 1 : 0);
