import { resolve } from 'node:path';
import { pathToFileURL } from 'node:url';
// Debian's Chromium, headless, as these scripts start it. WebGL is software (SwiftShader)
// unless the machine has a GPU; the flags keep Chromium from reaching the network.
import { chromium } from 'playwright-core';

export const CHROMIUM = process.env.PRIMO_CHROMIUM || '/usr/bin/chromium';

export async function launch(extra = []) {
  return chromium.launch({
    executablePath: CHROMIUM,
    args: [
      '--no-sandbox',
      '--disable-gpu',
      '--disable-quic',
      '--no-first-run',
      '--disable-background-networking',
      '--disable-component-update',
      '--disable-sync',
      ...extra,
    ],
  });
}

// A page of the viewer with its console errors and page errors collected.
export async function openViewer(browser, file, { hash = '', width = 1280, height = 720 } = {}) {
  const page = await browser.newPage({ viewport: { width, height } });
  const errors = [];
  page.on('console', (m) => { if (m.type() === 'error') errors.push(m.text()); });
  page.on('pageerror', (e) => errors.push('page error: ' + e.message));
  page.on('requestfailed', (r) => errors.push('request failed: ' + r.url()));
  // A relative path is the shell's (node tools/browser-check/bench.mjs demo/index.html).
  await page.goto(pathToFileURL(resolve(file)).href + hash);
  await page.waitForFunction(() => document.body.dataset.status === 'drawn', null, { timeout: 120000 });
  return { page, errors };
}
