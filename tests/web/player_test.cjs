// Loads an exported labbra web player in headless Chromium (Debian's, driven by playwright-core),
// from a local static server, fails on any console error, and screenshots the face at given times.
// usage: node player_test.cjs NODE_MODULES PLAYER_DIR OUT_DIR NAME=TIME[@VIEW] ...
// Writes OUT_DIR/NAME.png for each shot and OUT_DIR/result.json.
'use strict';
const fs = require('fs');
const http = require('http');
const path = require('path');

const [nodeModules, playerDir, outDir, ...shots] = process.argv.slice(2);
const { chromium } = require(path.join(nodeModules, 'playwright-core'));

const types = { '.html': 'text/html', '.js': 'text/javascript', '.json': 'application/json', '.glb': 'model/gltf-binary',
                '.wav': 'audio/wav', '.png': 'image/png' };
const server = http.createServer((req, res) => {
  const rel = decodeURIComponent(new URL(req.url, 'http://x').pathname).replace(/^\/+/, '') || 'index.html';
  const file = path.resolve(playerDir, rel);
  if (!file.startsWith(path.resolve(playerDir)) || !fs.existsSync(file) || fs.statSync(file).isDirectory()) {
    res.writeHead(404);
    res.end();
    return;
  }
  res.writeHead(200, { 'Content-Type': types[path.extname(file)] || 'application/octet-stream' });
  fs.createReadStream(file).pipe(res);
});

(async () => {
  await new Promise((r) => server.listen(0, '127.0.0.1', r));
  const url = `http://127.0.0.1:${server.address().port}/index.html`;
  fs.mkdirSync(outDir, { recursive: true });
  // The flags the machine notes give for this closed network (playwright starts Chromium with a
  // fresh profile of its own), and SwiftShader for WebGL.
  const browser = await chromium.launch({
    executablePath: '/usr/bin/chromium',
    args: ['--headless', '--no-sandbox', '--disable-quic', '--no-first-run', '--disable-background-networking',
           '--disable-component-update', '--disable-sync', '--use-angle=swiftshader',
           '--enable-unsafe-swiftshader', '--ignore-gpu-blocklist'],
  });
  const errors = [];
  const result = { url, errors, shots: [] };
  try {
    const page = await browser.newPage({ viewport: { width: 900, height: 1000 }, deviceScaleFactor: 1 });
    page.on('console', (m) => { if (m.type() === 'error') errors.push(m.text()); });
    page.on('pageerror', (e) => errors.push(String(e)));
    page.on('requestfailed', (r) => errors.push('request failed: ' + r.url()));
    await page.goto(url);
    await page.waitForFunction(() => window.labbra && window.labbra.ready === true, null, { timeout: 120000 });
    result.info = await page.evaluate(() => window.labbra.info);
    // The voice loads and is as long as the animation.
    await page.waitForFunction(() => document.getElementById('audio').readyState >= 1, null, { timeout: 60000 });
    result.audioDuration = await page.evaluate(() => document.getElementById('audio').duration);
    for (const shot of shots) {
      const [name, spec] = shot.split('=');
      const [time, view] = spec.split('@');
      await page.evaluate(([t, v]) => window.labbra.show(t, v), [Number(time), view || 'front']);
      const file = path.join(outDir, name + '.png');
      await page.locator('#face').screenshot({ path: file });
      result.shots.push({ name, time: Number(time), view: view || 'front', file });
    }
    // The whole page as a person sees it, captions on, at the last shot's time.
    await page.check('#captions');
    await page.screenshot({ path: path.join(outDir, 'page.png') });
    // The controls exist and respond: the speed menu keeps the pitch, the scrubber covers the clip.
    result.controls = await page.evaluate(() => ({
      preservesPitch: document.getElementById('audio').preservesPitch,
      speeds: [...document.getElementById('speed').options].map((o) => Number(o.value)),
      scrubMax: Number(document.getElementById('scrub').max),
      plot: !!document.getElementById('plot').getContext('2d'),
    }));
  } catch (e) {
    errors.push('test: ' + (e && e.message ? e.message : String(e)));
  } finally {
    await browser.close();
    server.close();
  }
  fs.writeFileSync(path.join(outDir, 'result.json'), JSON.stringify(result, null, 1));
  if (errors.length) {
    console.error(errors.join('\n'));
    process.exit(1);
  }
})();
