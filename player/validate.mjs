// Validates binary glTF files with the Khronos glTF-Validator (npm `gltf-validator`) and exits
// non-zero when any file has an error, cannot be read, or none is given.
// Usage: node player/validate.mjs FILE.glb [FILE.glb ...]
import { readFile } from 'node:fs/promises';
import validator from 'gltf-validator';

const files = process.argv.slice(2);
if (files.length === 0) {
  console.error('usage: node validate.mjs FILE.glb [FILE.glb ...]');
  process.exit(2);
}
let failed = 0;
for (const file of files) {
  try {
    const report = await validator.validateBytes(new Uint8Array(await readFile(file)), {
      uri: file,
      maxIssues: 100,
      // Resources are inside the .glb; anything external is refused.
      externalResourceFunction: (uri) => Promise.reject(new Error(`external resource ${uri}`)),
    });
    const { numErrors, numWarnings, numInfos, numHints, messages } = report.issues;
    console.log(`${file}: ${numErrors} errors, ${numWarnings} warnings, ${numInfos} infos, ${numHints} hints`);
    for (const m of messages) {
      const level = ['error', 'warning', 'info', 'hint'][m.severity] ?? m.severity;
      console.log(`  ${level} ${m.code} ${m.pointer ?? ''}: ${m.message}`);
    }
    if (numErrors > 0) failed += 1;
  } catch (e) {
    console.error(`${file}: ${e.message ?? e}`);
    failed += 1;
  }
}
process.exit(failed === 0 ? 0 : 1);
