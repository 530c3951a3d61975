// Bundles entry.js (the parts of three.js the viewer uses) into one classic script that
// defines `THREE`, minified, with three.js's MIT licence in front, and writes it where
// `primo demo` embeds it from. Usage: npm ci && node build.mjs
import { build } from 'esbuild';
import { readFileSync, writeFileSync } from 'node:fs';

const version = JSON.parse(readFileSync('node_modules/three/package.json', 'utf8')).version;
const licence = readFileSync('node_modules/three/LICENSE', 'utf8').trim();
const out = await build({
  entryPoints: ['entry.js'],
  bundle: true,
  format: 'iife',
  globalName: 'THREE',
  minify: true,
  legalComments: 'none',
  target: 'es2020',
  write: false,
  logLevel: 'warning',
});
const header = `/*! three.js ${version} (https://threejs.org), the parts primo's viewer uses, bundled by\n tools/three-vendor/build.mjs with esbuild.\n\n${licence}\n*/\n`;
const code = header + out.outputFiles[0].text;
if (/<\/script/i.test(code)) throw new Error('the bundle contains </script');
writeFileSync('../../crates/primo-cli/assets/three.min.js', code);
console.log(`three.js ${version}: ${code.length} bytes`);
