// Drives the demo's index.html in headless Chromium for tests/viewer.rs and prints one JSON
// object of what it saw; screenshots go into OUT_DIR.
// Usage: node viewer.mjs DEMO/index.html OUT_DIR [MODEL.primo.json [STYLES.primo.json]]
//
// * requests: every URL the page asked for that is not file:, data: or blob: (none offline)
// * errors: console errors and page errors
// * live_a.png, live_b.png: the live crowd at two times, camera fixed
// * body.png (WebGL) and sticks.png (WebGL disabled: the 2-D fallback): one character close up
// * replay_a.png, replay_b.png: movie7 at 1 s and 4 s
// * rates: the page's measured decay rate for all-to-all N = 5 at 0.5 and 3 k_min
// * panel: the stability numbers the panel shows; plot: its layout (label and tick boxes)
// * nav: the circle scenario (12 characters): paths, goals and what is drawn of them; after
//   30 s the panel's goals reached and closest approach; nav_paths.png / nav_bare.png: the
//   scene from above with and without them
// * styles (with STYLES, a model of the styles `normal` and `slow`): 4 characters' labels as
//   built, half way through a 1 s morph of all to `slow` and after it, after the controls set
//   character 1 to a mix at once, and the error of an unknown style
// * crowd1000: 1000 characters live: errors, frames per second (not asserted: a benchmark)
import { launch, openViewer } from './launch.mjs';

const [file, out, modelFile, stylesFile, setFile] = process.argv.slice(2);
const result = { requests: [], errors: [] };
const browser = await launch();
const { page, errors } = await openViewer(browser, file, { hash: '#paused=1' });
page.on('request', (r) => { if (!/^(file|data|blob):/.test(r.url())) result.requests.push(r.url()); });
result.renderer = await page.evaluate(() => document.body.dataset.renderer);
const frames = (n = 3) => page.evaluate((n) => new Promise((done) => { let k = 0; const f = () => (++k >= n ? done() : requestAnimationFrame(f)); requestAnimationFrame(f); }), n);
const live = async (o) => { await page.evaluate((o) => { window.primoViewer.setLive(o); window.primoViewer.setPaused(true); }, o); await frames(); };
const advance = async (secs) => { for (let t = 0; t < secs; t += 10) await page.evaluate((s) => window.primoViewer.advance(s), Math.min(10, secs - t)); await page.waitForTimeout(300); await frames(); };

// The panel's numbers and the plot's layout.
await live({ graph: 'all', n: 5, k: 0.6, seed: 1, leaderAlpha: null });
result.panel = await page.evaluate(() => window.primoViewer.panel());
await advance(3);
result.plot = await page.evaluate(() => window.primoViewer.plotLayout());
// The drawn bodies' lowest point (metres) over two gait cycles of walking, every 0.1 s.
result.lowest = Infinity;
for (let k = 0; k < 25; k++) {
  result.lowest = Math.min(result.lowest, await page.evaluate(() => { window.primoViewer.advance(0.1); return window.primoViewer.lowestDrawn(); }));
}

// Two times of the live crowd, the camera fixed on the start.
await live({ graph: 'all', n: 5, k: 0.6, seed: 1 });
await page.evaluate(() => window.primoViewer.camera({ yaw: 0.6, pitch: 0.3, dist: 9, target: [2.4, 0.9, 1.5] }));
await frames();
await page.screenshot({ path: `${out}/live_a.png` });
await advance(1);
await page.screenshot({ path: `${out}/live_b.png` });

// One character close up, from the side.
const closeUp = async (p, name) => {
  await p.evaluate(() => { const v = window.primoViewer; v.setLive({ graph: 'all', n: 2, k: 0.6, seed: 1 }); v.setPaused(true); v.advance(0.5); });
  await p.evaluate(() => {
    const v = window.primoViewer, c = v.state.cast, P = c.points, sk = c.skeletons[0], o = 3 * sk.pelvis;
    v.camera({ yaw: -Math.PI / 2 + 0.25, pitch: 0.12, dist: 3.2, target: [P[o], 0.85, P[o + 2]] });
  });
  await p.evaluate(() => new Promise((done) => requestAnimationFrame(() => requestAnimationFrame(done))));
  await p.screenshot({ path: `${out}/${name}.png`, clip: { x: 0, y: 0, width: 900, height: 720 } });
};
await closeUp(page, 'body');

// The measured decay rate at half and three times k_min.
const kMin = result.panel.k_min;
result.rates = [];
for (const factor of [0.5, 3]) {
  await live({ graph: 'all', n: 5, k: factor * kMin, seed: 1 });
  await advance(40);
  const p = await page.evaluate(() => window.primoViewer.panel());
  result.rates.push({ factor, k: p.k, rate: p.measured_rate, shown: await page.evaluate(() => document.getElementById('rate').textContent) });
}

// A perturbation raises the dispersion of a synchronised group.
await live({ graph: 'all', n: 5, k: 0.6, seed: 1 });
await advance(15);
const before = await page.evaluate(() => window.primoViewer.state.engine.dispersion());
await page.evaluate(() => window.primoViewer.perturb(2));
await advance(1);
result.perturb = { before, after: await page.evaluate(() => window.primoViewer.state.engine.dispersion()) };

// Extras: a style label, a goal and a path are drawn.
await page.evaluate(() => { window.primoViewer.setLive({ graph: 'ring', n: 4, k: 1, seed: 2, extras: [{ style: 'brisk', goal: [3, 8], path: [[0, 0], [1, 4], [3, 8]] }, {}, { style: 'elderly' }] }); window.primoViewer.setPaused(true); });
await frames();
result.labels = await page.evaluate(() => [...document.querySelectorAll('#labels div')].map((d) => d.textContent));
result.extras = await page.evaluate(() => window.primoViewer.state.live.characters.slice(0, 3));
await page.evaluate(() => window.primoViewer.setLive({ extras: null }));

// Navigation: the circle scenario live; every character's path and goal drawn and the way
// to its waypoint; the panel's goals reached and closest approach after 30 s.
await live({ scenario: 'circle', n: 12, seed: 1 });
await page.evaluate(() => window.primoViewer.camera({ yaw: 0.6, pitch: 1.2, dist: 26, target: [0, 0, 0] }));
await frames();
result.nav = await page.evaluate(() => ({ navigation: window.primoViewer.state.live.navigation, characters: window.primoViewer.state.live.characters.map((c) => ({ path: c.path, goal: c.goal, waypoints: c.waypoints })), drawn: window.primoViewer.drawn() }));
await page.screenshot({ path: `${out}/nav_paths.png` });
await page.evaluate(() => window.primoViewer.showExtras(false));
await frames();
await page.screenshot({ path: `${out}/nav_bare.png` });
await page.evaluate(() => window.primoViewer.showExtras(true));
await advance(30);
await page.evaluate(() => window.primoViewer.refreshPanel());
result.nav.after = await page.evaluate(() => window.primoViewer.panel());
// A character sent by a click on the floor: select character 0 (standing at its goal), click
// the floor at (2, 3) m; 30 s later it stands there.
await page.evaluate(() => window.primoViewer.select(0));
const at = await page.evaluate(() => { const s = window.primoViewer.view().project([2, 0, 3]); const r = document.getElementById('stage').getBoundingClientRect(); return s && [r.left + s[0], r.top + s[1]]; });
if (at) await page.mouse.click(at[0], at[1]);
await frames();
result.send = await page.evaluate(() => ({ goal: window.primoViewer.state.cast.characters[0].goal || null, status: document.getElementById('status').textContent, arrival: window.primoViewer.state.engine.navigation().arrival_secs[0] }));
await advance(30);
result.send.after = await page.evaluate(() => { const V = window.primoViewer.state, c = V.cast.characters[0], sk = V.cast.skeletons[c.model], p = 3 * (c.offset + sk.pelvis); return { arrival: V.engine.navigation().arrival_secs[0], pelvis: [V.cast.points[p], V.cast.points[p + 2]] }; });
await live({ scenario: '' });

// A model file given to the page (the "open model…" button; dropping one does the same).
if (modelFile) {
  await page.setInputFiles('#file', modelFile);
  await page.waitForFunction(() => document.getElementById('model').options.length === 2, null, { timeout: 60000 });
  await frames();
  result.opened = await page.evaluate(() => ({ models: document.getElementById('model').options.length, selected: document.getElementById('model').value, built: window.primoViewer.state.live.models[0].model }));
}

// A model of several styles: labels show each character's mix, live through a morph; the
// controls set one character's.
if (stylesFile) {
  await page.setInputFiles('#file', stylesFile);
  await page.waitForFunction(() => document.getElementById('model').options.length === 3, null, { timeout: 60000 });
  await live({ graph: 'all', n: 4, k: 0.6, seed: 1, extras: null });
  const labels = () => page.evaluate(() => window.primoViewer.labels());
  const s = { controls: await page.evaluate(() => !document.getElementById('styleControls').hidden), names: await page.evaluate(() => [...document.querySelectorAll('#styleNames option')].map((o) => o.value)) };
  s.built = await labels();
  s.set = await page.evaluate(() => window.primoViewer.setStyle('all', 'slow', 1));
  await advance(0.5);
  s.half = await labels();
  s.halfBoxes = await page.evaluate(() => window.primoViewer.labelBoxes());
  await advance(0.6);
  s.after = await labels();
  await page.evaluate(() => window.primoViewer.select(1));
  await page.selectOption('#styleWho', 'selected');
  await page.fill('#styleMix', 'normal=0.7,slow=0.3');
  await page.fill('#styleSecs', '0');
  await page.click('#styleApply');
  await frames();
  s.clicked = await labels();
  s.status = await page.evaluate(() => document.getElementById('status').textContent);
  s.unknown = await page.evaluate(() => window.primoViewer.setStyle('all', 'brisk', 0));
  await frames();
  s.unchanged = await labels();
  result.styles = s;
  await page.evaluate(() => window.primoViewer.select(null));
}

// A character set: behaviour buttons for the selected character, through its arbitration.
if (setFile) {
  const count = await page.evaluate(() => document.getElementById('model').options.length);
  await page.setInputFiles('#file', setFile);
  await page.waitForFunction((n) => document.getElementById('model').options.length === n + 1, count, { timeout: 60000 });
  await live({ graph: 'all', n: 3, k: 0.5, seed: 1, extras: null });
  const b = {};
  b.buttons = await page.evaluate(() => [...document.querySelectorAll('#behaviourButtons button[data-behaviour]')].map((x) => x.dataset.behaviour));
  b.before = await page.evaluate(() => window.primoViewer.state.engine.behaviours().playing);
  await page.evaluate(() => window.primoViewer.select(0));
  await page.click('#behaviourButtons button[data-behaviour="swing"]');
  await advance(0.5);
  await frames();
  const state = await page.evaluate(() => window.primoViewer.state.engine.behaviours());
  b.after = state.playing;
  b.selected = state.selected;
  b.state = await page.evaluate(() => document.getElementById('behaviourState').textContent);
  await page.screenshot({ path: `${out}/behaviours.png` });
  // "stop here" holds the selected character standing; "walk on" lets it go.
  await page.evaluate(() => window.primoViewer.select(1));
  await page.click('#behaviourButtons button[data-hold="true"]');
  await advance(3);
  b.stopped = await page.evaluate(() => window.primoViewer.state.engine.behaviours().standing);
  await page.click('#behaviourButtons button[data-hold="false"]');
  await advance(2);
  b.walked_on = await page.evaluate(() => window.primoViewer.state.engine.behaviours().standing);
  await page.evaluate(() => window.primoViewer.select(null));
  // A model without gestures or moves hides the buttons.
  await page.selectOption('#model', '0');
  await live({ graph: 'all', n: 3, k: 0.5, seed: 1, extras: null });
  b.hidden_without = await page.evaluate(() => document.getElementById('behaviourBox').hidden);
  result.behaviours = b;
}

// The paper's scenarios replay.
await page.evaluate(() => { window.primoViewer.setReplay('movie7', 1); window.primoViewer.setPaused(true); });
await frames();
await page.screenshot({ path: `${out}/replay_a.png` });
await page.evaluate(() => window.primoViewer.setReplay('movie7', 4));
await frames();
await page.screenshot({ path: `${out}/replay_b.png` });

// 1000 characters, running.
await page.evaluate(() => { window.primoViewer.setLive({ graph: 'all', n: 1000, k: 0.6, seed: 1 }); window.primoViewer.setPaused(false); });
await page.waitForTimeout(4000);
await page.evaluate(() => window.primoViewer.resetFps());
await page.waitForTimeout(3000);
result.crowd1000 = await page.evaluate(() => ({ characters: window.primoViewer.state.cast.characters.length, fps: window.primoViewer.fps(), render_scale: window.primoViewer.renderScale() }));
result.errors.push(...errors);
result.errors.push(...(await page.evaluate(() => document.body.dataset.errors)).split(';').filter(Boolean));

// The same close-up without WebGL: the 2-D fallback's stick figures.
const b2 = await launch(['--disable-webgl']);
const fallback = await openViewer(b2, file, { hash: '#paused=1' });
result.fallback_renderer = await fallback.page.evaluate(() => document.body.dataset.renderer);
await closeUp(fallback.page, 'sticks');
// The fallback draws a navigation scenario's paths too (no errors).
await fallback.page.evaluate(() => { window.primoViewer.setLive({ scenario: 'crossing', n: 8 }); window.primoViewer.advance(2); });
await fallback.page.evaluate(() => new Promise((done) => requestAnimationFrame(() => requestAnimationFrame(done))));
fallback.errors.push(...(await fallback.page.evaluate(() => document.body.dataset.errors)).split(';').filter(Boolean));
result.fallback_errors = fallback.errors;
await b2.close();
await browser.close();
console.log(JSON.stringify(result));
