// Frames per second of the demo viewer in headless Chromium with N characters stepping live
// (all-to-all, k = 0.6) and drawn, measured over requestAnimationFrame frames.
// Usage: node bench.mjs DEMO/index.html [--characters 1000] [--seconds 10] [--width 1280]
//        [--height 720] [--settle 6] [--hash '#scale=1'] [--scenario circle|crossing|follow-path]
// (--scenario: the characters walk a navigation scenario instead of standing in a grid)
// Prints one JSON line: characters, fps, frame_ms (median), step_ms, viewport, renderer, and
// cpu_ms_per_frame: the CPU time all of Chromium's processes used per frame (user + system,
// from /proc): what a frame costs whatever else the machine runs, where fps depends on it.
import { launch, openViewer } from './launch.mjs';
import { readdirSync, readFileSync } from 'node:fs';

// CPU seconds (user + system) of every process descended from this one (Linux /proc).
function childCpuSecs() {
  const procs = new Map();
  for (const d of readdirSync('/proc')) {
    if (!/^\d+$/.test(d)) continue;
    try {
      const stat = readFileSync(`/proc/${d}/stat`, 'utf8');
      const f = stat.slice(stat.lastIndexOf(')') + 2).split(' ');
      procs.set(+d, { ppid: +f[1], ticks: +f[11] + +f[12] });
    } catch { /* gone */ }
  }
  const mine = (pid) => { for (let p = pid, k = 0; p > 1 && k < 64; p = (procs.get(p) || { ppid: 0 }).ppid, k++) if (p === process.pid) return true; return false; };
  let ticks = 0;
  for (const [pid, p] of procs) if (pid !== process.pid && mine(pid)) ticks += p.ticks;
  return ticks / 100; // USER_HZ
}

const args = process.argv.slice(2);
const file = args[0];
const opt = (name, dflt) => { const i = args.indexOf('--' + name); return i >= 0 ? args[i + 1] : dflt; };
const characters = +opt('characters', 1000), seconds = +opt('seconds', 10);
const width = +opt('width', 1280), height = +opt('height', 720), hash = opt('hash', '');
const browser = await launch();
const { page, errors } = await openViewer(browser, file, { hash, width, height });
const scenario = opt('scenario', null);
await page.evaluate(([n, scenario]) => window.primoViewer.setLive(scenario ? { scenario, n } : { graph: 'all', n, k: 0.6 }), [characters, scenario]);
// Let the dynamic resolution of software rendering settle first.
await page.waitForTimeout(+opt('settle', 6) * 1000);
const cpu0 = childCpuSecs();
const result = await page.evaluate(async (seconds) => {
  const v = window.primoViewer;
  const times = [];
  const t0 = performance.now();
  await new Promise((done) => {
    const tick = (now) => { times.push(now); if (now - t0 < seconds * 1000) requestAnimationFrame(tick); else done(); };
    requestAnimationFrame(tick);
  });
  const frames = times.length - 1;
  const gaps = times.slice(1).map((t, i) => t - times[i]).sort((a, b) => a - b);
  // The engine alone: one 60 Hz step of the whole crowd.
  const e = v.state.engine, s0 = performance.now();
  for (let i = 0; i < 20; i++) e.step(1);
  return {
    fps: (times.length - 1) / ((times[times.length - 1] - times[0]) / 1000),
    frame_ms: gaps[Math.floor(gaps.length / 2)],
    step_ms: (performance.now() - s0) / 20,
    characters_drawn: v.state.cast.characters.length,
    renderer: document.body.dataset.renderer,
    render_scale: v.renderScale(),
    lod: v.lod ? v.lod() : null,
    frames,
  };
}, seconds);
// (The 20 engine steps above are in the CPU time too: a fraction of a frame's.)
result.cpu_ms_per_frame = 1000 * (childCpuSecs() - cpu0) / result.frames;
const gl = await page.evaluate(() => { const g = document.createElement('canvas').getContext('webgl2'); const d = g && g.getExtension('WEBGL_debug_renderer_info'); return g ? g.getParameter(d ? d.UNMASKED_RENDERER_WEBGL : g.RENDERER) : 'none'; });
console.log(JSON.stringify({ characters, scenario, ...result, viewport: [width, height], gl, errors }));
await browser.close();
