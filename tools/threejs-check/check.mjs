// Usage: node check.mjs FILE.bvh...
// For each file prints one JSON line: {"file", "bones", "frames", "tracks", "duration"},
// or {"file", "error"} when three.js's BVHLoader cannot parse it (exit code 1 then).
import { readFileSync } from 'node:fs';
import { BVHLoader } from 'three/examples/jsm/loaders/BVHLoader.js';

let failed = false;
for (const file of process.argv.slice(2)) {
  try {
    const text = readFileSync(file, 'utf8');
    const result = new BVHLoader().parse(text);
    const times = result.clip.tracks.length ? result.clip.tracks[0].times.length : 0;
    const finite = result.clip.tracks.every((t) => t.values.every(Number.isFinite));
    console.log(JSON.stringify({
      file,
      bones: result.skeleton.bones.length,
      frames: times,
      tracks: result.clip.tracks.length,
      duration: result.clip.duration,
      finite,
    }));
  } catch (e) {
    failed = true;
    console.log(JSON.stringify({ file, error: String(e && e.message || e) }));
  }
}
process.exit(failed ? 1 : 0);
