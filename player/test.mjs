// Headless-browser test of the player: serves player/ and one .glb on 127.0.0.1, opens the page
// in Debian's chromium through playwright-core, waits for the animation, takes two screenshots a
// second apart and checks by pixel statistics that the avatar is drawn (enough pixels differ
// from the background) and moves (the two screenshots differ). Portrait and landscape screens.
// Usage: node player/test.mjs FILE.glb [OUT_DIR]   (exit 0 pass, 1 fail)
import { createServer } from 'node:http';
import { mkdtemp, mkdir, readFile, writeFile, rm } from 'node:fs/promises';
import { tmpdir } from 'node:os';
import { extname, join, normalize, resolve, dirname } from 'node:path';
import { fileURLToPath } from 'node:url';
import { chromium } from 'playwright-core';

const here = dirname(fileURLToPath(import.meta.url));
const glb = process.argv[2];
const outDir = resolve(process.argv[3] ?? join(here, 'test-out'));
if (!glb) {
  console.error('usage: node test.mjs FILE.glb [OUT_DIR]');
  process.exit(2);
}
// A pixel is the avatar's when a channel differs from the page background (#181a20) by more than
// this; two screenshots differ at a pixel when a channel differs by more than this.
const CHANNEL_TOL = 16;
// The avatar covers at least this share of the screen (upper-body framing: measured near 30 %).
const MIN_DRAWN = 0.05;
// At least this share of the screen changes in one second of signing.
const MIN_MOVED = 0.002;

const types = { '.html': 'text/html', '.js': 'text/javascript', '.mjs': 'text/javascript', '.glb': 'model/gltf-binary' };
const glbBytes = await readFile(glb);
const server = createServer(async (req, res) => {
  const path = decodeURIComponent(new URL(req.url, 'http://x').pathname);
  try {
    let body;
    if (path === '/clip.glb') {
      body = glbBytes;
    } else {
      const file = normalize(join(here, path === '/' ? 'index.html' : path));
      if (!file.startsWith(here)) throw new Error('outside');
      body = await readFile(file);
    }
    res.writeHead(200, { 'content-type': types[extname(path)] ?? 'application/octet-stream' });
    res.end(body);
  } catch {
    res.writeHead(404);
    res.end();
  }
});
await new Promise((ok) => server.listen(0, '127.0.0.1', ok));
const url = `http://127.0.0.1:${server.address().port}/index.html?src=clip.glb`;

const profile = await mkdtemp(join(tmpdir(), 'stgt-player-'));
// A persistent context is how playwright takes a fresh --user-data-dir.
const browser = await chromium.launchPersistentContext(profile, {
  executablePath: process.env.CHROMIUM ?? '/usr/bin/chromium',
  headless: true,
  args: [
    '--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
    '--disable-background-networking', '--disable-component-update', '--disable-sync',
    // WebGL on the CPU: with the GPU off, Chromium draws WebGL only through SwiftShader.
    '--use-angle=swiftshader', '--enable-unsafe-swiftshader',
  ],
});

// Decodes a PNG in a blank page (2D canvas) and returns its RGBA pixels.
async function pixels(page, png) {
  return page.evaluate(async (b64) => {
    const img = new Image();
    img.src = `data:image/png;base64,${b64}`;
    await img.decode();
    const c = document.createElement('canvas');
    c.width = img.width;
    c.height = img.height;
    const g = c.getContext('2d');
    g.drawImage(img, 0, 0);
    return { w: img.width, h: img.height, data: Array.from(g.getImageData(0, 0, img.width, img.height).data) };
  }, png.toString('base64'));
}

const bg = [0x18, 0x1a, 0x20];
let failed = false;
await mkdir(outDir, { recursive: true });
try {
  const decoder = await browser.newPage();
  for (const [name, viewport] of [['portrait', { width: 540, height: 960 }], ['landscape', { width: 960, height: 540 }]]) {
    const page = await browser.newPage();
    await page.setViewportSize(viewport);
    const logs = [];
    page.on('console', (m) => logs.push(m.text()));
    page.on('pageerror', (e) => logs.push(String(e)));
    await page.goto(url);
    try {
      await page.waitForFunction(() => window.stgtPlayer?.state !== 'loading' && (window.stgtPlayer?.frames ?? 0) > 5, null, { timeout: 60_000 });
    } catch (e) {
      throw new Error(`${name}: the player did not start: ${JSON.stringify(await page.evaluate(() => window.stgtPlayer))} ${logs.join(' | ')}`);
    }
    const info = await page.evaluate(() => window.stgtPlayer);
    if (info.state !== 'playing') throw new Error(`${name}: ${info.error} ${logs.join(' | ')}`);
    const a = await page.screenshot();
    const t0 = await page.evaluate(() => window.stgtPlayer.time);
    await page.waitForTimeout(1000);
    const b = await page.screenshot();
    const t1 = await page.evaluate(() => window.stgtPlayer.time);
    await writeFile(join(outDir, `${name}-0.png`), a);
    await writeFile(join(outDir, `${name}-1.png`), b);
    const pa = await pixels(decoder, a);
    const pb = await pixels(decoder, b);
    const n = pa.w * pa.h;
    let drawn = 0;
    let moved = 0;
    for (let i = 0; i < n; i++) {
      let isAvatar = false;
      let differs = false;
      for (let k = 0; k < 3; k++) {
        if (Math.abs(pa.data[4 * i + k] - bg[k]) > CHANNEL_TOL) isAvatar = true;
        if (Math.abs(pa.data[4 * i + k] - pb.data[4 * i + k]) > CHANNEL_TOL) differs = true;
      }
      if (isAvatar) drawn++;
      if (differs) moved++;
    }
    const ok = drawn / n >= MIN_DRAWN && moved / n >= MIN_MOVED;
    console.log(
      `${name} ${pa.w}x${pa.h}: ${info.tracks} tracks, ${info.duration.toFixed(2)} s clip, ` +
      `clock ${t0.toFixed(2)} -> ${t1.toFixed(2)} s; avatar ${(100 * drawn / n).toFixed(1)} % of pixels ` +
      `(need ${100 * MIN_DRAWN} %), moved ${(100 * moved / n).toFixed(2)} % (need ${100 * MIN_MOVED} %): ${ok ? 'ok' : 'FAIL'}`,
    );
    if (!ok) failed = true;
    await page.close();
  }
} catch (e) {
  console.error(String(e.message ?? e));
  failed = true;
} finally {
  await browser.close();
  server.close();
  await rm(profile, { recursive: true, force: true });
}
process.exit(failed ? 1 : 0);
