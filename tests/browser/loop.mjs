// The whole teaching loop through the studio's browser UI, as a technician would do it, in
// Debian's headless Chromium driven by playwright-core: open the URL with its token → load the
// puzzle → record a demonstration by guiding with keys and one by the scripted demonstrator →
// inspect the segments, merge two, undo, approve → augment with progress → the graph shows
// seven nodes → run on green, the active node moves, success → move the board, run, the
// correction prompt says what was expected and what was observed → record the correction by
// guiding, accept it: the new version's diff against the one that ran. Bad input on the way: a
// wrong token, a refused edit (422), control taken by another page (409), a lost stream.
//
// Every step is kept as a screenshot in target/figures/browser/ (CI artefacts), axe-core
// checks each view for serious or critical violations, and the page's frame times with the
// 60 Hz telemetry flowing are measured over 30 s and printed (a figure, not an assertion).
//
// Run: node tests/browser/loop.mjs (after `cargo build --release -p studio-server` and the
// app's build: tests/run-all.sh does both). EC_STUDIO_BIN, CHROMIUM override the paths.

import { spawn } from 'node:child_process';
import { mkdirSync, mkdtempSync, readdirSync, readFileSync, rmSync, writeFileSync } from 'node:fs';
import { createRequire } from 'node:module';
import { tmpdir } from 'node:os';
import { dirname, join, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';
import { gzipSync } from 'node:zlib';
import { chromium } from 'playwright-core';

const here = dirname(fileURLToPath(import.meta.url));
const root = resolve(here, '../..');
const require = createRequire(import.meta.url);
const AXE = readFileSync(require.resolve('axe-core/axe.min.js'), 'utf8');
const bin = process.env.EC_STUDIO_BIN ?? join(root, 'target/release/studio');
const browserPath = process.env.CHROMIUM ?? '/usr/bin/chromium';
const shots = join(root, 'target/figures/browser');
rmSync(shots, { recursive: true, force: true });
mkdirSync(shots, { recursive: true });

let step = 0;
const t0 = Date.now();
const log = (...a) => console.log(`[${((Date.now() - t0) / 1000).toFixed(1)} s]`, ...a);
const failures = [];
function check(cond, what) {
  if (!cond) {
    failures.push(what);
    console.error(`FAILED: ${what}`);
    throw new Error(what);
  }
  log(`ok: ${what}`);
}

// --- the studio ------------------------------------------------------------------------------
const data = mkdtempSync(join(tmpdir(), 'ec-browser-'));
const server = spawn(bin, ['serve', '--addr', '127.0.0.1:0', '--data-dir', data, '--speed', '8'], {
  cwd: root,
  env: { ...process.env, RUST_BACKTRACE: '0', RUST_LOG: process.env.RUST_LOG ?? 'warn' },
  stdio: ['ignore', 'pipe', 'pipe'],
});
let serverErr = '';
server.stderr.on('data', (d) => {
  serverErr = (serverErr + d).slice(-20000);
});
const url = await new Promise((ok, fail) => {
  let out = '';
  const timer = setTimeout(() => fail(new Error(`the studio printed no URL in 60 s:\n${out}\n${serverErr}`)), 60000);
  server.stdout.on('data', (d) => {
    out += d;
    const m = out.match(/open (http:\/\/\S+\/\?token=\S+)/);
    if (m) {
      clearTimeout(timer);
      ok(m[1]);
    }
  });
  server.on('exit', (c) => fail(new Error(`the studio exited (${c}) before printing its URL:\n${out}\n${serverErr}`)));
});
const origin = new URL(url).origin;
log(`studio at ${origin}`);

const browser = await chromium.launch({
  executablePath: browserPath,
  headless: true,
  args: [
    '--no-sandbox',
    '--disable-gpu',
    '--disable-quic',
    '--no-first-run',
    '--disable-background-networking',
    '--disable-component-update',
    '--disable-sync',
  ],
});

async function shot(page, name) {
  step += 1;
  const file = join(shots, `${String(step).padStart(2, '0')}-${name}.png`);
  await page.screenshot({ path: file });
  log(`screenshot ${file}`);
}

/** axe-core on the page as it is: no serious or critical violation. */
async function axe(page, where) {
  if (!(await page.evaluate(() => 'axe' in window))) await page.addScriptTag({ content: AXE });
  const r = await page.evaluate(async () => {
    const res = await window.axe.run(document, { resultTypes: ['violations'] });
    return res.violations.map((v) => ({
      id: v.id,
      impact: v.impact,
      help: v.help,
      nodes: v.nodes.slice(0, 3).map((n) => `${n.target.join(' ')}: ${(n.failureSummary ?? '').replace(/\s+/g, ' ').slice(0, 200)}`),
    }));
  });
  const bad = r.filter((v) => v.impact === 'serious' || v.impact === 'critical');
  for (const v of r) log(`  axe ${where}: ${v.impact} ${v.id} — ${v.help} (${v.nodes.join('; ')})`);
  check(bad.length === 0, `axe: no serious or critical violation in ${where} (${bad.map((v) => v.id).join(', ') || 'none'})`);
}

const until = async (what, f, ms = 60000, every = 100) => {
  const end = Date.now() + ms;
  for (;;) {
    const v = await f();
    if (v) return v;
    if (Date.now() > end) check(false, `${what} (waited ${ms / 1000} s)`);
    await new Promise((r) => setTimeout(r, every));
  }
};

const view = async (page, id) => {
  await page.click(`nav.tabs [data-view="${id}"]`);
  await page.waitForSelector(`nav.tabs [data-view="${id}"][aria-current="page"]`);
};

let frames = null;
let current = null;
try {
  const context = await browser.newContext({ viewport: { width: 1280, height: 800 } });
  const page = await context.newPage();
  current = page;
  const consoleErrors = [];
  page.on('console', (m) => {
    if (m.type() === 'error') consoleErrors.push(m.text());
  });
  page.on('pageerror', (e) => consoleErrors.push(String(e)));

  const streamSockets = [];
  await page.routeWebSocket(/\/api\/v1\/stream/, (ws) => {
    ws.connectToServer();
    streamSockets.push(ws);
  });

  // A wrong token: a sign-in message, not a broken page.
  await page.goto(`${origin}/?token=not-the-token`);
  await page.waitForSelector('text=EC Studio');
  const signin = await page.textContent('body');
  check(/token/i.test(signin) && /studio serve/.test(signin), 'a wrong token shows the sign-in message');
  await shot(page, 'wrong-token-sign-in');

  // The URL with its token: the studio, not a status page.
  await page.goto(url);
  await page.waitForSelector('button.estop');
  check(new URL(page.url()).search === '', 'the token left the address bar');
  await until('the task loaded at start is shown', async () => /insertion puzzle/.test(await page.textContent('header')));
  await until('the stream is live', async () => (await page.textContent('header')).includes('live'));
  await page.click('text=Take control');
  await page.waitForSelector('text=you have control');

  // Scene: load the puzzle.
  await page.selectOption('label:has-text("Task") select', 'insertion_puzzle');
  await page.selectOption('label:has-text("Variant") select', 'orange');
  await page.click('button:has-text("Load")');
  await page.waitForSelector('text=Loaded insertion puzzle / orange');
  await until('both cameras show pictures', async () => (await page.$$('figure.cam img')).length === 2);
  await until('the cameras run near 10 Hz', async () => {
    const t = await page.textContent('figure.cam figcaption');
    const fps = Number(/([\d.]+) fps/.exec(t)?.[1] ?? 0);
    return fps > 3;
  }, 20000);
  await until('the gauge reads the wrist', async () => /Fx .* N/.test(await page.textContent('.gauge-axes')));
  await shot(page, 'scene-puzzle-loaded');
  await axe(page, 'Scene');

  // Teach: a short demonstration guided with the keys.
  await view(page, 'teach');
  await page.fill('label:has-text("Name") input', 'guided-keys');
  await page.click('text=Record by guiding');
  await page.waitForSelector('text=Stop recording');
  const z0 = await page.evaluate(() => window.ecStudio.latest.position[2]);
  await page.locator('main').click({ position: { x: 5, y: 5 } });
  await page.keyboard.down('KeyF'); // down, at the normal speed (3 cm/s)
  await page.waitForTimeout(400);
  await page.keyboard.up('KeyF');
  await page.keyboard.down('KeyW');
  await page.waitForTimeout(600);
  await page.keyboard.up('KeyW');
  await page.waitForTimeout(300);
  const z1 = await page.evaluate(() => window.ecStudio.latest.position[2]);
  check(z0 - z1 > 0.01, `the F key moved the hand down (${((z0 - z1) * 100).toFixed(1)} cm)`);
  await shot(page, 'teach-guiding-with-keys');
  // A gamepad (the Gamepad API, faked here): the left stick pushed forward moves the hand +x.
  const x0 = await page.evaluate(() => window.ecStudio.latest.position[0]);
  await page.evaluate(() => {
    const pad = { connected: true, id: 'test pad', axes: [0, -1, 0, 0], buttons: [{ pressed: false }] };
    navigator.getGamepads = () => [pad];
    setTimeout(() => (pad.axes = [0, 0, 0, 0]), 500);
  });
  await page.waitForTimeout(900);
  const x1 = await page.evaluate(() => window.ecStudio.latest.position[0]);
  await page.evaluate(() => (navigator.getGamepads = () => []));
  check(x1 - x0 > 0.005, `the gamepad's stick moved the hand forward (${((x1 - x0) * 100).toFixed(1)} cm)`);
  await page.click('text=Stop recording');
  await page.waitForSelector('text=Guided recording: done', { timeout: 60000 });
  await shot(page, 'teach-guided-recorded');

  // Teach: the scripted demonstrator.
  await page.fill('label:has-text("Name") input', 'scripted-1');
  await page.click('text=Run the scripted demonstrator');
  await page.waitForSelector('text=Scripted demonstration: done', { timeout: 120000 });
  await page.waitForSelector('text=Review its segments');
  await shot(page, 'teach-scripted-recorded');
  await axe(page, 'Teach');

  // Segments: inspect, merge two, undo, a refused edit, approve.
  await page.click('text=Review its segments');
  await page.waitForSelector('.segbar .seg-block');
  const demoOption = await page.$eval('label:has-text("Demonstration") select', (s) => s.selectedOptions[0].textContent);
  check(/scripted-1/.test(demoOption), `the segments shown are the scripted demonstration's (${demoOption})`);
  await until('four plots are drawn', async () => (await page.$$('.plot canvas')).length >= 4);
  const count = async () => (await page.$$('.segbar .seg-block')).length;
  check((await count()) === 7, `the scripted puzzle demonstration has 7 segments (${await count()})`);
  await shot(page, 'segments-automatic');
  await page.click('.segbar .seg-block >> nth=1');
  await page.click('button:has-text("Merge with segment 3")');
  await until('the merge leaves 6 segments', async () => (await count()) === 6);
  await shot(page, 'segments-merged');
  await page.click('button:has-text("Undo")');
  await until('undo brings back 7 segments', async () => (await count()) === 7);
  // Split the selected segment where the cursor is over the plots, relabel one; undo each.
  await page.click('.segbar .seg-block >> nth=3');
  const plotBox = await page.locator('.plot >> nth=0').boundingBox();
  await page.mouse.move(plotBox.x + plotBox.width * 0.55, plotBox.y + plotBox.height / 2);
  await page.click('button:has-text("Split at")');
  await until('the split makes 8 segments', async () => (await count()) === 8);
  await page.click('button:has-text("Undo")');
  await until('undo brings back 7 segments', async () => (await count()) === 7);
  await page.click('.segbar .seg-block >> nth=0');
  await page.click('button:has-text("Mark as in contact")');
  await page.waitForSelector('text=labelled in contact');
  await page.click('button:has-text("Undo")');
  await page.waitForSelector('text=labelled free space');
  // A boundary dragged with the pointer: the boundary between segments 6 and 7 moves by about
  // 0.4 s (a legal move: both keep their waypoints).
  const before6 = await page.$eval('.segbar .handle >> nth=5', (h) => Number(h.getAttribute('aria-valuenow')));
  const bar = await page.locator('.segbar').boundingBox();
  const h6 = await page.locator('.segbar .handle >> nth=5').boundingBox();
  const secsPerPx = await page.evaluate(() => {
    const hs = [...document.querySelectorAll('.segbar .handle')];
    const a = hs[0].getBoundingClientRect().x, b = hs[5].getBoundingClientRect().x;
    return (Number(hs[5].getAttribute('aria-valuenow')) - Number(hs[0].getAttribute('aria-valuenow'))) / (b - a);
  });
  await page.mouse.move(h6.x + h6.width / 2, bar.y + bar.height / 2);
  await page.mouse.down();
  await page.mouse.move(h6.x + h6.width / 2 - 0.4 / secsPerPx, bar.y + bar.height / 2, { steps: 6 });
  await page.mouse.up();
  await until('the dragged boundary moved', async () => {
    const now = await page.$eval('.segbar .handle >> nth=5', (h) => Number(h.getAttribute('aria-valuenow')));
    return Math.abs(now - (before6 - 0.4)) < 0.15;
  }, 10000);
  check((await count()) === 7, 'the drag kept 7 segments');
  await shot(page, 'segments-boundary-dragged');
  await page.click('button:has-text("Undo")');
  await until('undo puts the boundary back', async () => {
    const now = await page.$eval('.segbar .handle >> nth=5', (h) => Number(h.getAttribute('aria-valuenow')));
    return Math.abs(now - before6) < 0.01;
  }, 10000);
  // A boundary dragged past its neighbour: refused (422), said beside what was tried.
  await page.focus('.segbar .handle >> nth=0');
  for (let i = 0; i < 24; i++) await page.keyboard.press('Shift+ArrowRight');
  await page.keyboard.press('Enter');
  await page.waitForSelector('.refusal');
  const refusal = await page.textContent('.refusal');
  check(/Tried to move the boundary after segment 1/.test(refusal) && /Refused/.test(refusal), `a refused edit is said in words: "${refusal.slice(0, 160)}"`);
  check((await count()) === 7, 'the refused edit changed nothing');
  await shot(page, 'segments-refused-edit');
  await page.click('button:has-text("Approve")');
  await page.waitForSelector('text=· approved');
  await shot(page, 'segments-approved');
  await axe(page, 'Segments');

  // Augment, with progress and the live probe log.
  await page.click('button:has-text("Augment →")');
  await page.click('button:has-text("Start augmentation")');
  await until('the probe log fills while augmentation runs', async () => (await page.$$('table.log tbody tr')).length >= 2, 60000);
  const midway = await page.$eval('.progress .bar', (b) => Number(b.getAttribute('aria-valuenow') ?? NaN));
  await shot(page, 'augment-in-progress');
  await page.waitForSelector('text=Augmentation: done', { timeout: 120000 });
  const probes = (await page.$$('table.log tbody tr')).length;
  const done = await page.$eval('.progress .bar', (b) => [Number(b.getAttribute('aria-valuenow')), Number(b.getAttribute('aria-valuemax'))]);
  check(done[0] === done[1] && done[1] > 0 && midway >= 1 && midway < done[1], `progress went from ${midway} to ${done[0]} of ${done[1]}`);
  check(probes >= 10, `the log lists every probe and verdict (${probes} rows)`);
  await shot(page, 'augment-done');
  await axe(page, 'Augment');

  // The graph: seven nodes.
  await page.click('button:has-text("See its graph")');
  await page.waitForSelector('svg.graph g.node');
  const nodes = await page.$$eval('svg.graph g.node', (g) => g.map((n) => n.getAttribute('data-node')));
  check(nodes.length === 7, `the graph shows seven nodes (${nodes.join(' ')})`);
  const labels = await page.$$eval('svg.graph .edge-label', (t) => t.map((x) => x.textContent));
  check(labels.length === 6 && labels.includes('a new contact') && labels.includes('the contact breaks'), `its edges say the events (${labels.join(', ')})`);
  await page.click('svg.graph g.node[data-node="p2"]');
  await page.waitForSelector('#node-h:has-text("p2 · plane")');
  const p2 = await page.textContent('section[aria-labelledby="node-h"]');
  check(/Slides on a plane with normal/.test(p2) && /probe: free/.test(p2), `the node's details say what augmentation found ("${p2.replace(/\s+/g, ' ').slice(0, 160)}")`);
  await shot(page, 'policy-graph');
  await axe(page, 'Policy');

  // Run on green; the frame times are measured over 30 s from here, telemetry flowing.
  await view(page, 'run');
  await page.evaluate(() => {
    const s = window.ecStudio;
    window.__frames = { deltas: [], t0: performance.now(), tel0: s.telemetryCount, last: 0, done: false, long: [] };
    const f = window.__frames;
    try {
      new PerformanceObserver((l) => {
        for (const e of l.getEntries()) if (!f.done) f.long.push(e.duration);
      }).observe({ type: 'longtask' });
    } catch {
      f.long = null;
    }
    const tick = (now) => {
      if (f.last) f.deltas.push(now - f.last);
      f.last = now;
      if (now - f.t0 < 30000) requestAnimationFrame(tick);
      else {
        f.done = true;
        f.tel = s.telemetryCount - f.tel0;
        f.secs = (now - f.t0) / 1000;
      }
    };
    requestAnimationFrame(tick);
  });
  await page.selectOption('label:has-text("Variant") select', 'green');
  await page.fill('label:has-text("Seed") input', '1');
  await page.click('button:has-text("▶ Run")');
  const seen = new Set();
  let shotMid = false;
  await until(
    'the run ends',
    async () => {
      const a = await page.$eval('.run-view svg.graph', (s) => s.querySelector('g.node[data-active]')?.getAttribute('data-node') ?? null).catch(() => null);
      if (a) seen.add(a);
      if (a && seen.size >= 3 && !shotMid) {
        shotMid = true;
        await shot(page, 'run-green-active-node');
      }
      return (await page.$('[data-outcome]')) !== null;
    },
    120000,
    50,
  );
  check(seen.size >= 4, `the active node moved through the graph (${[...seen].join(' → ')})`);
  const outcome = await page.getAttribute('[data-outcome]', 'data-outcome');
  check(outcome === 'success', `the run on green succeeded (${await page.textContent('.outcome h3')})`);
  const timeline = await page.$$eval('.timeline li', (l) => l.map((x) => x.textContent));
  check(timeline.some((t) => /p1 started/.test(t)) && timeline.some((t) => /finished/.test(t)), `the event timeline lists the run (${timeline.length} events)`);
  await shot(page, 'run-green-success');
  await axe(page, 'Run');

  // A run stopped from the page: the job ends cancelled, the robot holds.
  await page.click('button:has-text("▶ Run")');
  await page.waitForSelector('text=Run: running');
  await page.waitForTimeout(500);
  await page.click('button:has-text("■ Stop")');
  await page.waitForSelector('text=Run: stopped', { timeout: 30000 });
  await until('the robot holds after the stop', async () => /robot: hold/.test(await page.textContent('header')), 10000);

  // The board moved 6 cm: the wrist camera finds it (the policy augmented here took its
  // reference pictures), and the run succeeds.
  await page.check('label:has-text("move the board") input');
  await page.fill('label:has-text("x, cm") input', '6');
  await page.fill('label:has-text("Seed") input', '2');
  await page.click('button:has-text("▶ Run")');
  await page.waitForSelector('text=Run: running');
  await page.waitForSelector('[data-outcome]', { timeout: 120000 });
  const moved = await page.textContent('.outcome');
  check(
    (await page.getAttribute('[data-outcome]', 'data-outcome')) === 'success' && /the camera found the board moved by (59|60|61)\.\d mm/.test(moved),
    `the run with the board moved 6 cm succeeds, aligned by the camera ("${moved.replace(/\s+/g, ' ').slice(0, 200)}")`,
  );
  await shot(page, 'run-board-moved-found-by-camera');

  // The board moved 15 cm, past what the alignment accepts: the correction prompt says what
  // was expected and what happened.
  await page.fill('label:has-text("x, cm") input', '15');
  await page.click('button:has-text("▶ Run")');
  await page.waitForSelector('[role="dialog"][data-correction]', { timeout: 120000 });
  const prompt = await page.textContent('[role="dialog"]');
  check(
    /running step p1 \(a free space primitive\)/.test(prompt) &&
      /It expected a new contact/.test(prompt) &&
      /Instead it observed that the wrist camera could not find the scene/.test(prompt) &&
      /Why: no visual alignment/.test(prompt),
    `the prompt says what was expected and observed: "${prompt.slice(0, 260)}"`,
  );
  await page.waitForSelector('[role="dialog"] img.prompt-shot');
  await shot(page, 'correction-prompt');
  await axe(page, 'the correction prompt');
  // "Later" leaves the request open, said in the header; it opens the prompt again.
  await page.click('[role="dialog"] button:has-text("Later")');
  await page.waitForSelector('button.requests:has-text("1 correction request open")');
  await page.click('button.requests');
  await page.waitForSelector('[role="dialog"][data-correction]');
  await page.click('[role="dialog"] button:has-text("Record a correction by guiding")');
  await page.waitForSelector('text=Finish the correction');
  // The prompt docks; the guiding keys are in Teach: the hand is lifted a little with R.
  await page.click('button:has-text("Open the guiding keys")');
  await page.waitForSelector('nav.tabs [data-view="teach"][aria-current="page"]');
  const zc0 = await page.evaluate(() => window.ecStudio.latest.position[2]);
  await page.locator('main h2.view-title').click();
  await page.keyboard.down('KeyR');
  await page.waitForTimeout(400);
  await page.keyboard.up('KeyR');
  await page.waitForTimeout(300);
  const zc1 = await page.evaluate(() => window.ecStudio.latest.position[2]);
  check(zc1 - zc0 > 0.005, `the correction was guided: the hand rose ${((zc1 - zc0) * 100).toFixed(1)} cm`);
  await shot(page, 'correction-guiding');
  await page.click('text=Finish the correction');
  await page.waitForSelector('text=is recorded: accept it into the policy', { timeout: 60000 });
  await page.waitForSelector('[role="dialog"] button:has-text("Accept into the policy")');
  await shot(page, 'correction-recorded');
  await axe(page, 'the prompt with a recorded correction');

  // Accepted: a new version of the policy, shown against the version that ran.
  await page.click('[role="dialog"] button:has-text("Accept into the policy")');
  await page.waitForSelector('nav.tabs [data-view="policy"][aria-current="page"]', { timeout: 60000 });
  await page.waitForSelector('text=What changed from id 1 to id 2', { timeout: 30000 });
  const diffText = await page.textContent('section[aria-labelledby="diff-h"]');
  check(
    /nodes added: none/.test(diffText) && /p1/.test(diffText) && /corrected_by/.test(diffText),
    `the correction's version differs in p1 ("${diffText.replace(/\s+/g, ' ').slice(0, 200)}")`,
  );
  const made = await page.textContent('.notices');
  check(/Version 2 of '.*' made: 'p1' replays the correction/.test(made ?? ''), `the studio says what the correction made ("${(made ?? '').replace(/\s+/g, ' ').slice(0, 200)}")`);
  await shot(page, 'policy-diff-of-the-correction');
  await axe(page, 'Policy with a diff');

  frames = await until('the 30 s frame measurement ends', () => page.evaluate(() => (window.__frames.done ? window.__frames : null)), 60000, 500);

  // Keyboard only: F5 opens the policy, Tab reaches a node, Enter shows what was found there.
  await page.keyboard.press('F5');
  await page.waitForSelector('nav.tabs [data-view="policy"][aria-current="page"]');
  // The view key moves the keyboard's place to the view a tick later (main.tsx): wait for it,
  // or it lands after the focus below and takes it back (CI, stop 32: "p3 → <main ...>").
  await page.waitForFunction(() => document.activeElement?.id === 'main');
  await page.focus('svg.graph g.node[data-node="p3"]');
  const focused = await page.evaluate(() => document.activeElement?.getAttribute('data-node') ?? document.activeElement?.tagName);
  await page.keyboard.press('Tab');
  const next = await page.evaluate(() => document.activeElement?.getAttribute('data-node') ?? document.activeElement?.outerHTML.slice(0, 80));
  check(focused === 'p3' && next === 'p4', `Tab goes from node p3 to p4 (${focused} → ${next})`);
  await page.keyboard.press('Enter');
  await page.waitForSelector('#node-h:has-text("p4")');
  await shot(page, 'policy-by-keyboard');

  const requests = await until('the answered request is listed as accepted', async () => {
    const r = await page.evaluate(() => window.ecStudio.s.corrections.map((c) => c.status));
    return r.length === 1 && r[0] === 'accepted' ? r : null;
  }, 10000);
  check(!(await page.$('button.requests')), `no correction request left open (${requests.join(', ')})`);

  // Another page takes control while this one holds it: refused (409), said in words.
  const other = await (await browser.newContext({ viewport: { width: 1280, height: 800 } })).newPage();
  await other.goto(url);
  await other.waitForSelector('button.estop');
  await other.click('text=Take control');
  await other.waitForSelector('.notice.error');
  const taken = await other.textContent('.notice.error');
  check(/Tried to take control/.test(taken) && /conflict/i.test(taken), `taken control is said in words: "${taken.slice(0, 160)}"`);
  await shot(other, 'control-taken-elsewhere');
  // It asks instead; this page hands over; the other page has control, this one watches.
  await other.click('button:has-text("Ask for control")');
  await other.waitForSelector('text=asked — waiting for');
  await page.waitForSelector('header >> text=asks for control');
  await shot(page, 'control-asked-for');
  await page.click('button:has-text("Hand over")');
  await other.waitForSelector('text=you have control', { timeout: 10000 });
  await until('this page watches', async () => /has control/.test(await page.textContent('header .control')), 10000);
  // The other page gives it back: released, and this page takes it again.
  await other.click('button:has-text("Release")');
  await until('nobody has control', async () => /nobody has control/.test(await page.textContent('header .control')), 10000);
  await page.click('text=Take control');
  await page.waitForSelector('text=you have control');

  // A lost stream reconnects and says so: the test cuts the page's WebSocket (it routes the
  // stream through itself to the studio, as a flaky network or a proxy would).
  check(streamSockets.length > 0, `the stream goes through the test's route (${streamSockets.length} connection(s))`);
  streamSockets.at(-1).close({ code: 4000, reason: 'network cut by the test' });
  await until('the page says the stream is lost', async () => /stream lost/.test(await page.textContent('header')), 20000, 20);
  await shot(page, 'stream-lost');
  await page.waitForSelector('text=The live stream is back', { timeout: 20000 });
  await until('the stream is live again', async () => (await page.textContent('header')).includes('live'), 20000);
  await shot(page, 'stream-reconnected');

  // The e-stop from the keyboard (space), in any view; then recover.
  await view(page, 'scene');
  await page.keyboard.press('Space');
  await until('space stops the robot', async () => /robot: stopped/.test(await page.textContent('header')), 10000);
  await shot(page, 'estop-by-space');
  await page.click('button.recover');
  await until('recovered', async () => !/robot: stopped/.test(await page.textContent('header')), 10000);

  // Every error this page said was one the test provoked: the e-stop's own message.
  const errors = await page.evaluate(() => window.ecStudio.errorLog);
  check(errors.every((e) => /^stop the robot \(e-stop\)|^E-STOP: the robot holds/.test(e)), `no unexpected error on the page (${errors.join(' | ') || 'none'})`);

  // The token goes bad mid-session (the studio restarted): the page signs out, in words.
  await page.route('**/api/v1/status', (r) => r.fulfill({ status: 401, contentType: 'application/json', body: '{"error":"this server needs its token"}' }));
  await page.waitForSelector('text=Sign in', { timeout: 10000 });
  const out = await page.textContent('main');
  check(/no longer\) valid/.test(out) && /studio serve/.test(out), 'an expired token mid-session shows the sign-in message');
  await shot(page, 'expired-token-sign-in');
  await axe(page, 'the sign-in page');

  check(consoleErrors.filter((e) => !/Failed to load resource|WebSocket/.test(e)).length === 0, `no script errors on the page (${consoleErrors.join(' | ').slice(0, 300)})`);
} catch (e) {
  console.error(e);
  if (current) {
    await shot(current, 'FAILED').catch(() => {});
    const st = await current
      .evaluate(() => {
        const s = window.ecStudio;
        return JSON.stringify({ errors: s.errorLog, follow: s.s.follow, jobs: Object.values(s.s.jobs).map((j) => `${j.id}:${j.kind}:${j.state}`), prompt: !!s.s.prompt, corrections: s.s.corrections.map((c) => c.status) });
      })
      .catch((e) => String(e));
    console.error(`page state: ${st}`);
  }
  if (!failures.length) failures.push(String(e));
} finally {
  await browser.close().catch(() => {});
  server.kill('SIGTERM');
}

// --- figures ---------------------------------------------------------------------------------
const assets = join(root, 'web/dist/assets');
const js = readdirSync(assets).filter((f) => f.endsWith('.js'));
const gz = js.reduce((n, f) => n + gzipSync(readFileSync(join(assets, f))).length, 0);
console.log(`JavaScript shipped: ${js.length} file(s), ${(gz / 1024).toFixed(1)} kB gzipped`);
if (gz > 300 * 1024) failures.push(`the JavaScript shipped is ${(gz / 1024).toFixed(0)} kB gzipped, over 300 kB`);
if (frames) {
  const d = [...frames.deltas].sort((a, b) => a - b);
  const q = (p) => d[Math.min(d.length - 1, Math.floor(p * d.length))];
  const fig = {
    secs: frames.secs,
    frames: d.length,
    telemetry_messages: frames.tel,
    telemetry_hz: frames.tel / frames.secs,
    frame_ms_p50: q(0.5),
    frame_ms_p95: q(0.95),
    frame_ms_p99: q(0.99),
    frame_ms_max: d.at(-1),
    long_tasks: frames.long ? frames.long.length : null,
    long_task_ms_total: frames.long ? frames.long.reduce((a, b) => a + b, 0) : null,
  };
  writeFileSync(join(shots, 'frames.json'), JSON.stringify(fig, null, 2));
  console.log(
    `frame time over ${fig.secs.toFixed(1)} s with telemetry at ${fig.telemetry_hz.toFixed(1)} Hz: p50 ${fig.frame_ms_p50.toFixed(1)} ms, p95 ${fig.frame_ms_p95.toFixed(1)} ms, p99 ${fig.frame_ms_p99.toFixed(1)} ms, max ${fig.frame_ms_max.toFixed(1)} ms (${fig.frames} frames); long tasks (> 50 ms): ${fig.long_tasks ?? 'n/a'}, ${fig.long_task_ms_total?.toFixed(0) ?? '?'} ms in all`,
  );
}
rmSync(data, { recursive: true, force: true });
console.log(`screenshots: ${shots}`);
if (failures.length) {
  console.error(`browser test FAILED: ${failures.join('; ')}`);
  if (serverErr) console.error(`studio log (last lines):\n${serverErr.split('\n').slice(-30).join('\n')}`);
  process.exit(1);
}
console.log(`browser test passed in ${((Date.now() - t0) / 1000).toFixed(0)} s`);
