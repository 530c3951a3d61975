// Usage: node bvh_fk.mjs FILE.bvh FRAME...
// Loads a BVH file with three.js's BVHLoader, poses its animation at each FRAME (index) and
// prints one JSON line per frame: {"frame", "joints": [[name, x, y, z], ...]}, the world
// position of every joint (End Sites left out) in the file's units.
import { readFileSync } from 'node:fs';
import { BVHLoader } from 'three/examples/jsm/loaders/BVHLoader.js';
import { AnimationMixer, LoopOnce, Vector3 } from 'three';

const [file, ...frames] = process.argv.slice(2);
const result = new BVHLoader().parse(readFileSync(file, 'utf8'));
const bones = result.skeleton.bones;
const root = bones[0];
const mixer = new AnimationMixer(root);
// Play once and hold the last frame (a repeating clip wraps its last keyframe to the first).
const action = mixer.clipAction(result.clip);
action.setLoop(LoopOnce, 1);
action.clampWhenFinished = true;
action.play();
const track = result.clip.tracks[0];
for (const f of frames.map(Number)) {
  mixer.setTime(track.times[f]);
  root.updateMatrixWorld(true);
  const joints = [];
  for (const b of bones) {
    if (b.name === 'ENDSITE') continue;
    const v = new Vector3();
    b.getWorldPosition(v);
    joints.push([b.name, v.x, v.y, v.z]);
  }
  console.log(JSON.stringify({ frame: f, joints }));
}
