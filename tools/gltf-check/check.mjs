// Usage: node check.mjs FILE.gltf|FILE.glb...
// Prints one JSON line per file with the validator's counts; exit code 1 if any file has errors.
import { readFileSync } from 'node:fs';
import { createRequire } from 'node:module';
const require = createRequire(import.meta.url);
const validator = require('gltf-validator');

let failed = false;
for (const file of process.argv.slice(2)) {
  const bytes = new Uint8Array(readFileSync(file));
  const report = await validator.validateBytes(bytes, { maxIssues: 50 });
  const errors = report.issues.messages.filter((m) => m.severity === 0);
  if (report.issues.numErrors > 0) failed = true;
  console.log(JSON.stringify({
    file,
    errors: report.issues.numErrors,
    warnings: report.issues.numWarnings,
    infos: report.issues.numInfos,
    hints: report.issues.numHints,
    animations: report.info ? report.info.animationCount : null,
    nodes: report.info ? report.info.nodeCount : null,
    skins: report.info ? report.info.skinCount : null,
    draw_calls: report.info ? report.info.drawCallCount : null,
    triangles: report.info ? report.info.totalTriangleCount : null,
    messages: errors.slice(0, 5).map((m) => `${m.code}: ${m.message} (${m.pointer || ''})`),
    warning_codes: [...new Set(report.issues.messages.filter((m) => m.severity === 1).map((m) => m.code))],
  }));
}
process.exit(failed ? 1 : 0);
