// Takes a labbra perception test (labbra evaluate human-test) in headless Chromium (Debian's,
// driven by playwright-core) as scripted listeners would: each types a name, plays every clip to
// its end (at 16x: the page itself is not changed for the test), answers from the grid and saves
// the answers file through the page's own download. Fails on any console error.
// usage: node human_test.cjs NODE_MODULES KIT_DIR OUT_DIR
// Listeners: "perfect" (answers what the key says, from file://), "random" (a seeded uniform
// guess; reloads the page half-way and must resume where it stopped), "grouper" (always another
// member of the presented consonant's visual group that the test has: p->b, f->v, ...). Writes OUT_DIR/answers-
// <listener>.json for each and OUT_DIR/result.json (the order each saw, the resumption check).
'use strict';
const fs = require('fs');
const http = require('http');
const path = require('path');

const [nodeModules, kitDir, outDir] = process.argv.slice(2);
const { chromium } = require(path.join(nodeModules, 'playwright-core'));
const testDir = path.join(kitDir, 'test');
const key = JSON.parse(fs.readFileSync(path.join(kitDir, 'key.json'), 'utf8'));
const consonantOf = Object.fromEntries(key.clips.map((c) => [c.clip, c.consonant]));
// The next member of each visual group (docs/lipreading.md), round the group.
const partner = { p: 'b', b: 'm', m: 'p', f: 'v', v: 'f', t: 'd', d: 'n', n: 'k', k: 'g', g: 't', s: 'z', z: 'ts',
                  ts: 'dz', dz: 's', l: 'r', r: 'l', L: 'J', J: 'L', S: 'tS', tS: 'dZ', dZ: 'S' };

const types = { '.html': 'text/html', '.js': 'text/javascript', '.mp4': 'video/mp4', '.wav': 'audio/wav' };
const server = http.createServer((req, res) => {
  const rel = decodeURIComponent(new URL(req.url, 'http://x').pathname).replace(/^\/+/, '') || 'index.html';
  const file = path.resolve(testDir, rel);
  if (!file.startsWith(path.resolve(testDir)) || !fs.existsSync(file) || fs.statSync(file).isDirectory()) {
    res.writeHead(404);
    res.end();
    return;
  }
  res.writeHead(200, { 'Content-Type': types[path.extname(file)] || 'application/octet-stream' });
  fs.createReadStream(file).pipe(res);
});

// A seeded generator for the random listener (mulberry32).
function generator(seed) {
  let a = seed >>> 0;
  return () => {
    a = (a + 0x6D2B79F5) >>> 0;
    let t = a;
    t = Math.imul(t ^ (t >>> 15), t | 1);
    t ^= t + Math.imul(t ^ (t >>> 7), t | 61);
    return ((t ^ (t >>> 14)) >>> 0) / 4294967296;
  };
}

// The next member of the consonant's group that the test has (itself when it has no other).
function otherInGroup(c) {
  for (let next = partner[c]; next && next !== c; next = partner[next]) if (key.consonants.includes(next)) return next;
  return c;
}

async function start(page, url, listener) {
  await page.goto(url);
  await page.waitForFunction(() => window.labbraTest && window.labbraTest.ready === true, null, { timeout: 30000 });
  // Every clip at 16x: the media elements are the page's own and persist across trials.
  await page.evaluate(() => { for (const m of document.querySelectorAll('video, audio')) m.defaultPlaybackRate = 16; });
  await page.fill('#listener', listener);
  await page.click('#begin');
}

// Answers until the end, or until `stopAfter` answers in this page; returns the clips seen.
async function answer(page, choose, stopAfter) {
  const seen = [];
  for (;;) {
    const screen = await page.waitForFunction(() => {
      const shown = document.querySelector('.screen.shown');
      if (!shown) return null;
      if (shown.id === 'trial' && document.querySelector('#grid button').disabled) return null;
      return shown.id;
    }, null, { timeout: 30000 });
    const id = await screen.jsonValue();
    if (id === 'done') return seen;
    if (id === 'block') {
      await page.click('#continue');
      continue;
    }
    if (seen.length === stopAfter) return seen;
    const clip = await page.evaluate(() => document.getElementById('stage').dataset.clip);
    seen.push(clip);
    await page.click(`#grid button[data-answer="${choose(clip)}"]`);
    // The next trial (or block, or the end) replaces this one.
    await page.waitForFunction((c) => {
      const shown = document.querySelector('.screen.shown');
      return !shown || shown.id !== 'trial' || document.getElementById('stage').dataset.clip !== c;
    }, clip, { timeout: 30000 });
  }
}

async function save(page, listener) {
  const [download] = await Promise.all([page.waitForEvent('download'), page.click('#save')]);
  const file = path.join(outDir, 'answers-' + listener + '.json');
  await download.saveAs(file);
  return { file, suggested: download.suggestedFilename() };
}

(async () => {
  await new Promise((r) => server.listen(0, '127.0.0.1', r));
  const httpUrl = `http://127.0.0.1:${server.address().port}/index.html`;
  const fileUrl = 'file://' + path.resolve(testDir, 'index.html');
  fs.mkdirSync(outDir, { recursive: true });
  const browser = await chromium.launch({
    executablePath: '/usr/bin/chromium',
    args: ['--headless', '--no-sandbox', '--disable-quic', '--no-first-run', '--disable-background-networking',
           '--disable-component-update', '--disable-sync', '--autoplay-policy=no-user-gesture-required'],
  });
  const errors = [];
  const result = { listeners: {} };
  const watch = (page) => {
    page.on('console', (m) => { if (m.type() === 'error') errors.push(m.text()); });
    page.on('pageerror', (e) => errors.push(String(e)));
    page.on('requestfailed', (r) => errors.push('request failed: ' + r.url()));
  };
  try {
    const random = generator(12345);
    const consonants = key.consonants;
    const strategies = {
      perfect: { url: fileUrl, choose: (clip) => consonantOf[clip] },
      random: { url: httpUrl, choose: () => consonants[Math.floor(random() * consonants.length)], resumeAfter: 5 },
      grouper: { url: httpUrl, choose: (clip) => otherInGroup(consonantOf[clip]) },
    };
    for (const [listener, s] of Object.entries(strategies)) {
      const context = await browser.newContext({ acceptDownloads: true, viewport: { width: 900, height: 1000 } });
      const page = await context.newPage();
      watch(page);
      await start(page, s.url, listener);
      let seen = [];
      const entry = {};
      if (s.resumeAfter) {
        seen = await answer(page, s.choose, s.resumeAfter);
        // The tab is closed and opened again: the same name resumes at the next trial.
        await start(page, s.url, listener);
        entry.resumedAt = await page.evaluate(() => document.getElementById('progress').textContent);
      }
      seen = seen.concat(await answer(page, s.choose, -1));
      if (listener === 'perfect') await page.screenshot({ path: path.join(outDir, 'done.png') });
      const saved = await save(page, listener);
      Object.assign(entry, { seen, ...saved });
      result.listeners[listener] = entry;
      await context.close();
    }
    // The grid as a listener sees it, mid-trial.
    const context = await browser.newContext({ viewport: { width: 900, height: 1000 } });
    const page = await context.newPage();
    watch(page);
    await start(page, httpUrl, 'picture');
    await page.click('#continue');
    await page.waitForFunction(() => !document.querySelector('#grid button').disabled, null, { timeout: 30000 });
    await page.screenshot({ path: path.join(outDir, 'trial.png') });
    await context.close();
  } catch (e) {
    errors.push('test: ' + (e && e.message ? e.message : String(e)));
  } finally {
    await browser.close();
    server.close();
  }
  result.errors = errors;
  fs.writeFileSync(path.join(outDir, 'result.json'), JSON.stringify(result, null, 1));
  if (errors.length) {
    console.error(errors.join('\n'));
    process.exit(1);
  }
})();
