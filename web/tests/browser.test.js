// The editor in a real browser (Debian's chromium through playwright-core) on
// graphs/hand_ar.json, as a person uses it: see the graph, be refused a wrong connection,
// see a param's error on its node and field, undo a deletion, save the same bytes, run
// with live stats and a preview, stop. Leaves a screenshot of the running editor in
// MXR_ARTEFACTS (default out/editor).
import { after, before, test } from 'node:test';
import assert from 'node:assert/strict';
import { existsSync, mkdirSync, mkdtempSync, readFileSync, statSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { chromium } from 'playwright-core';
import { REPO, serve } from './serve.js';

const ARTEFACTS = process.env.MXR_ARTEFACTS || join(REPO, 'out/editor');
const CHROMIUM = '/usr/bin/chromium';
const WEB = join(REPO, 'web/dist');

let server, browser, page, original;
const consoleErrors = [];

const node = (id) => page.locator(`.react-flow__node-mxr[data-id="${id}"]`);
const handle = (id, side, port) => page.locator(`.react-flow__node[data-id="${id}"] .react-flow__handle-${side}[data-handleid="${port}"]`);
const count = (selector) => page.locator(selector).count();

// Waits for `n` edges on the canvas; failing, says what the canvas holds and keeps a screenshot.
async function edgesDrawn(n) {
  try {
    await page.waitForFunction((k) => document.querySelectorAll('.react-flow__edge').length === k, n, { timeout: 20000 });
  } catch (e) {
    const shot = join(ARTEFACTS, 'editor-failed.png');
    await page.screenshot({ path: shot }).catch(() => {});
    const seen = await page.evaluate(() => ({
      nodes: document.querySelectorAll('.react-flow__node-mxr').length,
      edges: document.querySelectorAll('.react-flow__edge').length,
      handles: document.querySelectorAll('.react-flow__handle').length,
      viewport: document.querySelector('.react-flow__viewport')?.style.transform,
    }));
    throw new Error(`expected ${n} edges on the canvas, it holds ${JSON.stringify(seen)} (screenshot ${shot}): ${e.message}`);
  }
}

async function centre(locator) {
  const b = await locator.boundingBox();
  assert.ok(b, 'element has a box');
  return { x: b.x + b.width / 2, y: b.y + b.height / 2 };
}

before(async () => {
  assert.ok(existsSync(join(WEB, 'index.html')), 'web/dist is built (scripts/setup.sh builds it)');
  assert.ok(existsSync(CHROMIUM), 'chromium is installed (scripts/setup.sh installs it)');
  mkdirSync(ARTEFACTS, { recursive: true });
  server = await serve('graphs/hand_ar.json', { webDir: WEB });
  original = readFileSync(server.file, 'utf8');
  // A fresh profile each time (--user-data-dir, which Playwright passes for a persistent context).
  browser = await chromium.launchPersistentContext(mkdtempSync(join(tmpdir(), 'mxr-chromium-')), {
    executablePath: CHROMIUM,
    args: ['--headless', '--no-sandbox', '--disable-gpu', '--no-first-run', '--disable-background-networking',
      '--disable-component-update', '--disable-sync'],
    viewport: { width: 1600, height: 900 },
  });
  page = browser.pages()[0] || (await browser.newPage());
  page.on('pageerror', (e) => consoleErrors.push(e.message));
  page.on('console', (m) => m.type() === 'error' && consoleErrors.push(m.text()));
  await page.goto(server.url);
  await page.locator('.react-flow__node-mxr').first().waitFor();
});

after(async () => {
  if (browser) await browser.close();
  if (server) assert.equal(await server.stop(), 0, `graphrun serve exit status\n${server.log()}`);
});

test('open graphs/hand_ar.json: every node and every edge is on the canvas, no problems', { timeout: 60000 }, async () => {
  const doc = JSON.parse(original);
  await edgesDrawn(doc.edges.length);
  assert.equal(await count('.react-flow__node-mxr'), doc.nodes.length);
  for (const n of doc.nodes) assert.equal(await node(n.id).count(), 1, n.id);
  assert.equal(await count('.react-flow__edge'), doc.edges.length);
  for (const e of doc.edges) {
    const [from, out] = e.from.split('.'), [to, inp] = e.to.split('.');
    assert.equal(await handle(from, 'right', out).count(), 1, e.from);
    assert.equal(await handle(to, 'left', inp).count(), 1, e.to);
  }
  await page.locator('[data-problems="0"]').waitFor();
  // Partitions are coloured groups; the file's comment is on the canvas.
  assert.equal(await count('.mxr-hull.partition'), 2);
  assert.equal(await count('.mxr-comment'), 1);
});

test('an edge dragged between ports whose types do not connect is refused, saying why', { timeout: 30000 }, async () => {
  const edges = await count('.react-flow__edge');
  const from = await centre(handle('cam', 'right', 'hand'));       // spheres3d
  const to = await centre(handle('render', 'left', 'markers'));    // markers
  await page.mouse.move(from.x, from.y);
  await page.mouse.down();
  await page.mouse.move((from.x + to.x) / 2, (from.y + to.y) / 2, { steps: 8 });
  // While dragging, the ports it may not reach are dimmed and those it may are lit.
  await handle('render', 'left', 'markers').and(page.locator('.mxr-port-bad')).waitFor({ timeout: 10000 });
  await handle('touch', 'left', 'markers').and(page.locator('.mxr-port-bad')).waitFor({ timeout: 10000 });
  await page.mouse.move(to.x, to.y, { steps: 8 });
  await page.mouse.up();
  await page.locator('[data-toast]', { hasText: "connection refused: type mismatch: cam.hand gives 'spheres3d', render.markers expects 'markers'" }).waitFor();
  assert.equal(await count('.react-flow__edge'), edges);
  assert.equal(await page.locator('.mxr-brand .dirty').count(), 0, 'nothing changed');
});

test('an out-of-range param shows the loader\'s error on that node and that field; undo clears it', { timeout: 30000 }, async () => {
  await node('disparity').locator('.mxr-node-head').click();
  await page.locator('[data-inspect="disparity"]').waitFor();
  const field = page.locator('[data-field="block_size"]');
  await field.locator('input[data-param="block_size"]').fill('4');
  await field.locator('input[data-param="block_size"]').press('Enter');
  await page.locator('.mxr-node[data-node="disparity"].has-problems').waitFor();
  const message = await field.locator('.mxr-field-problem').innerText();
  assert.match(message, /^must be in \[5, \d+\] \(got 4\)$/);
  assert.equal(await node('disparity').locator('.mxr-node-problem').innerText(), message);
  assert.equal(await page.locator('.mxr-node.has-problems').count(), 1, 'only that node');
  await page.locator('[data-problems="1"]').waitFor();
  await page.locator('[data-action="undo"]').click();
  await page.locator('[data-problems="0"]').waitFor();
  assert.equal(await page.locator('.mxr-node.has-problems').count(), 0);
});

test('a deleted node comes back with its edges on undo', { timeout: 30000 }, async () => {
  const nodes = await count('.react-flow__node-mxr'), edges = await count('.react-flow__edge');
  await node('events').locator('.mxr-node-head').click();
  await page.keyboard.press('Delete');
  await page.waitForFunction((n) => document.querySelectorAll('.react-flow__node-mxr').length === n, nodes - 1);
  await edgesDrawn(edges - 1);
  assert.equal(await node('events').count(), 0);
  await page.locator('[data-action="undo"]').click();
  await page.waitForFunction((n) => document.querySelectorAll('.react-flow__node-mxr').length === n, nodes);
  await edgesDrawn(edges);
  assert.equal(await node('events').count(), 1);
});

test('save after those edits and their undos: the file keeps every byte', { timeout: 30000 }, async () => {
  await page.locator('[data-action="save"]').click();
  await page.locator('[data-toast]', { hasText: 'saved hand_ar.json' }).waitFor();
  assert.equal(readFileSync(server.file, 'utf8'), original);
  // A real edit is saved, in the canonical layout, and undone the same way: a param that
  // the graph file graphs/parts/hand.json declares, set on the node that uses it.
  await node('hand').locator('.mxr-node-head').click();
  await page.locator('input[data-param="h_min"]').fill('2');
  await page.locator('input[data-param="h_min"]').press('Enter');
  await page.locator('.mxr-brand .dirty').waitFor();
  await page.keyboard.press('Control+s');
  await page.waitForFunction(() => !document.querySelector('.mxr-brand .dirty'));
  const edited = readFileSync(server.file, 'utf8');
  assert.equal(edited, original.replace('"partition": "vision",\n      "ui": {"pos": [520', '"partition": "vision",\n      "params": {"h_min": 2},\n      "ui": {"pos": [520'));
  assert.notEqual(edited, original);
  await page.locator('.react-flow__pane').click({ position: { x: 20, y: 20 } });
  await page.keyboard.press('Control+z');
  await page.keyboard.press('Control+s');
  await page.waitForFunction(() => !document.querySelector('.mxr-brand .dirty'));
  assert.equal(readFileSync(server.file, 'utf8'), original);
});

test('run: stats tick on the nodes and edges, a preview changes; stop ends the run', { timeout: 90000 }, async () => {
  await page.locator('input.overrides').fill('cam.count=-1 cam.fps=15');
  await page.locator('[data-action="run"]').click();
  await page.locator('[data-run-state="running"]').waitFor();
  // hand (graphs/parts/hand.json) shows its inner nodes' stats together.
  const fired = async () => Number(await page.locator('[data-stats="hand"] .fired').innerText());
  await page.locator('[data-stats="hand"] .fired').waitFor();
  const first = await fired();
  await page.waitForFunction((n) => Number(document.querySelector('[data-stats="hand"] .fired')?.textContent) > n + 5, first);
  assert.match(await page.locator('[data-stats="hand"] .fps').innerText(), /^\d+\.\d fps$/);
  assert.ok((await count('.mxr-edge-label .queue')) > 0, 'queue fill on the edges');

  // The preview of cam.left: the ball moves, so two frames a moment apart differ.
  await node('cam').locator('.mxr-port.out', { hasText: 'left' }).click();
  const img = page.locator('[data-preview="cam.left"] img');
  await page.waitForFunction(() => {
    const i = document.querySelector('[data-preview="cam.left"] img');
    return i && i.complete && i.naturalWidth > 0;
  });
  const a = await img.screenshot();
  await page.waitForTimeout(700);
  const b = await img.screenshot();
  assert.notDeepEqual(a, b, 'the preview changed');
  await page.locator('[data-preview="cam.left"] [data-preview-frames]').waitFor();
  // The artefact: the running graph beside the colourised disparity of its block matcher.
  await node('disparity').locator('.mxr-port.out', { hasText: 'disparity' }).click();
  await page.waitForFunction(() => {
    const i = document.querySelector('[data-preview="disparity.disparity"] img');
    return i && i.complete && i.naturalWidth > 0;
  });
  await page.screenshot({ path: join(ARTEFACTS, 'editor_running.png') });

  await page.locator('[data-action="stop"]').click();
  await page.locator('[data-run-state="idle"]').waitFor({ timeout: 30000 });
  assert.match(await page.locator('.mxr-state').innerText(), /^done · \d+ frames$/);
  // out/ of the folder graphrun serve runs in, or of the graph's folder.
  const video = [join(server.scratch, 'out', 'hand_ar.avi'), join(server.scratch, 'graphs', 'out', 'hand_ar.avi')].find(existsSync);
  assert.ok(video && statSync(video).size > 0, 'the run wrote out/hand_ar.avi');
  // Run again right away: one run at a time, and a finished one frees the slot.
  await page.locator('input.overrides').fill('cam.count=5');
  await page.locator('[data-action="run"]').click();
  await page.locator('.mxr-state', { hasText: 'done · 5 frames' }).waitFor({ timeout: 30000 });
});

test('no errors in the page console', () => {
  assert.deepEqual(consoleErrors, []);
});
