// Usage: node gltf_fk.mjs FILE.glb TIME_SECS
// Loads a glTF with three.js's GLTFLoader, poses the first animation at TIME_SECS and prints
// the world position (metres) of every node with a name.
import { readFileSync } from 'node:fs';
import { GLTFLoader } from 'three/examples/jsm/loaders/GLTFLoader.js';
import { AnimationMixer, Vector3 } from 'three';

const [file, time] = [process.argv[2], parseFloat(process.argv[3])];
const buf = readFileSync(file);
const bytes = buf.buffer.slice(buf.byteOffset, buf.byteOffset + buf.byteLength);
new GLTFLoader().parse(bytes, '', (gltf) => {
  const mixer = new AnimationMixer(gltf.scene);
  mixer.clipAction(gltf.animations[0]).play();
  mixer.setTime(time);
  gltf.scene.updateMatrixWorld(true);
  const out = {};
  gltf.scene.traverse((o) => {
    if (o.name) {
      const v = new Vector3();
      o.getWorldPosition(v);
      out[o.name] = [v.x, v.y, v.z];
    }
  });
  console.log(JSON.stringify(out));
}, (e) => { console.error(String(e)); process.exit(1); });
