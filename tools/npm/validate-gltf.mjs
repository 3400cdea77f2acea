// node tools/npm/validate-gltf.mjs FILE.glb [--json]: Khronos' glTF validator on one file.
// Prints the counts and every message; exits 1 on any error or warning, 2 on a bad argument.
import { readFile } from 'node:fs/promises';
import { createRequire } from 'node:module';

const require = createRequire(import.meta.url);
const validator = require('gltf-validator');

const [file, flag] = process.argv.slice(2);
if (!file) {
  console.error('usage: node validate-gltf.mjs FILE.glb [--json]');
  process.exit(2);
}
let bytes;
try {
  bytes = new Uint8Array(await readFile(file));
} catch (e) {
  console.error(`${file}: ${e.message}`);
  process.exit(2);
}
const report = await validator.validateBytes(bytes, { maxIssues: 200 });
const i = report.issues;
if (flag === '--json') {
  console.log(JSON.stringify(report, null, 2));
} else {
  console.log(`${file}: ${i.numErrors} errors, ${i.numWarnings} warnings, ${i.numInfos} infos, ${i.numHints} hints` +
              ` (glTF validator ${report.validatorVersion})`);
  for (const m of i.messages) console.log(`  ${['error', 'warning', 'info', 'hint'][m.severity]} ${m.code} ${m.pointer ?? ''}: ${m.message}`);
}
process.exit(i.numErrors + i.numWarnings > 0 ? 1 : 0);
