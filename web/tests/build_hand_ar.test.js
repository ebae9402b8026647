// A person builds graphs/hand_ar.json in the editor from an empty page, without touching
// JSON: partitions and the name in the graph's inspector, every node from the palette
// (dropped where the shipped file has it), its id and params in the inspector, every edge
// dragged from an output to an input, Layout, Save as, Run. The saved file must hold the
// shipped graph's nodes, partitions, params and edges, and run.
// Not in ctest (73 s under load): `node --test web/tests/build_hand_ar.test.js`.
import { after, before, test } from 'node:test';
import assert from 'node:assert/strict';
import { existsSync, mkdirSync, mkdtempSync, readFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { chromium } from 'playwright-core';
import { REPO, serve } from './serve.js';

const ARTEFACTS = process.env.MXR_ARTEFACTS || join(REPO, 'out/editor');
const CHROMIUM = '/usr/bin/chromium';
const WEB = join(REPO, 'web/dist');
const shipped = JSON.parse(readFileSync(join(REPO, 'graphs/hand_ar.json'), 'utf8'));

let server, browser, page;
const consoleErrors = [];

const handle = (id, side, port) => page.locator(`.react-flow__node[data-id="${id}"] .react-flow__handle-${side}[data-handleid="${port}"]`);
const inspector = () => page.locator('.mxr-inspector');

async function centre(locator) {
  const b = await locator.boundingBox();
  assert.ok(b, 'element has a box');
  return { x: b.x + b.width / 2, y: b.y + b.height / 2 };
}

// Types into a text field and applies it (Enter), as a person does.
async function enter(field, text) {
  await field.fill(text);
  await field.press('Enter');
}

before(async () => {
  assert.ok(existsSync(join(WEB, 'index.html')), 'web/dist is built (scripts/setup.sh builds it)');
  mkdirSync(ARTEFACTS, { recursive: true });
  server = await serve('graphs/hand_ar.json', { webDir: WEB, open: false });
  browser = await chromium.launchPersistentContext(mkdtempSync(join(tmpdir(), 'mxr-chromium-')), {
    executablePath: CHROMIUM,
    args: ['--headless', '--no-sandbox', '--disable-gpu', '--no-first-run', '--disable-background-networking',
      '--disable-component-update', '--disable-sync'],
    viewport: { width: 2200, height: 1200 },  // the shipped layout at a zoom where ports can be hit
  });
  page = browser.pages()[0] || (await browser.newPage());
  page.on('pageerror', (e) => consoleErrors.push(e.message));
  page.on('console', (m) => m.type() === 'error' && consoleErrors.push(m.text()));
  await page.goto(server.url);
  await page.locator('.mxr-canvas').waitFor();
});

after(async () => {
  if (browser) await browser.close();
  if (server) assert.equal(await server.stop(), 0, `graphrun serve exit status\n${server.log()}`);
});

test('build hand_ar in the editor, save it, run it', { timeout: 240000 }, async () => {
  // The graph: its name; the new graph's vision pool gets the shipped thread count, and a
  // main-thread partition for rendering.
  const graph = page.locator('.mxr-inspector', { hasText: 'Partitions' });
  await enter(graph.locator('.mxr-param', { hasText: 'name' }).first().locator('input'), shipped.name);
  for (const [name, p] of Object.entries(shipped.partitions)) {
    const row = () => graph.locator('.mxr-partition-row', { has: page.locator(`.mono:text-is("${name}")`) });
    if ((await row().count()) === 0) {
      await graph.locator('input[placeholder="new partition"]').fill(name);
      await graph.getByRole('button', { name: 'add' }).click();
    }
    if (p.main_thread) await row().locator('input[type="checkbox"]').check();
    else await enter(row().locator('input[title="threads"]'), String(p.threads));
  }

  // Nodes dropped from the palette where the shipped file has them (its rows spread a
  // little: render is tall), at about the zoom at which the shipped graph fits. The first
  // node dropped into an empty graph is zoomed to, so the zoom is set after it.
  const zoomNow = () => page.evaluate(() => new DOMMatrix(getComputedStyle(document.querySelector('.react-flow__viewport')).transform).a);
  const canvas = await page.locator('.mxr-canvas').boundingBox();
  const xs = shipped.nodes.map((n) => n.ui.pos[0]), ys = shipped.nodes.map((n) => n.ui.pos[1]);
  const [x0, y0] = [Math.min(...xs), Math.min(...ys)];
  let zoom = null;
  const at = (n) => ({ x: 30 + (n.ui.pos[0] - x0) * zoom, y: 30 + (n.ui.pos[1] - y0) * zoom * 1.4 });
  const done = [];
  for (const n of shipped.nodes) {
    await page.locator('[data-search]').fill(n.type);
    const item = page.locator(`.mxr-palette-item[data-type="${n.type}"]`);
    await item.dragTo(page.locator('.mxr-canvas'), { targetPosition: zoom ? at(n) : { x: canvas.width / 2, y: canvas.height / 2 } });
    // The dropped node is selected, under an id made from its type: its id, partition, params.
    await page.waitForFunction((ids) => {
      const id = document.querySelector('.mxr-inspector[data-inspect]')?.dataset.inspect;
      return id && !ids.includes(id);
    }, done);
    await enter(page.locator('.mxr-inspector[data-inspect] [data-param="id"]'), n.id);
    done.push(n.id);
    const here = page.locator(`.mxr-inspector[data-inspect="${n.id}"]`);
    await here.waitFor();
    const partition = here.locator('.mxr-param', { hasText: 'partition' }).locator('select');
    if ((await partition.inputValue()) !== (n.partition || '')) await partition.selectOption(n.partition || '');
    for (const [name, value] of Object.entries(n.params || {})) {
      const field = here.locator(`[data-param="${name}"]`).first();
      const tag = await field.evaluate((el) => `${el.tagName}:${el.type}`);
      if (tag.startsWith('SELECT')) await field.selectOption(String(value));
      else if (tag === 'INPUT:checkbox') await field.setChecked(value === true);
      else if (tag.startsWith('TEXTAREA')) {
        await field.fill(String(value));  // a json param: a scene's file name, typed as it is
        await field.press('Control+Enter');
      } else await enter(field, String(value));
    }
    if (zoom === null) {
      while ((await zoomNow()) > 0.6) await page.locator('.react-flow__controls-zoomout').click();
      zoom = await zoomNow();
      // The first node, dragged by its head to where the others will be placed around it.
      const head = page.locator(`.react-flow__node[data-id="${n.id}"] .mxr-node-head`);
      const from = await centre(head), box = await head.boundingBox();
      const to = at(n);
      await page.mouse.move(from.x, from.y);
      await page.mouse.down();
      await page.mouse.move(canvas.x + to.x + box.width / 2, canvas.y + to.y + box.height / 2, { steps: 8 });
      await page.mouse.up();
    }
  }
  await page.locator('[data-search]').fill('');
  assert.equal(await page.locator('.react-flow__node-mxr').count(), shipped.nodes.length);

  // Every edge, dragged from its output to its input.
  for (const e of shipped.edges) {
    const [from, out] = e.from.split('.'), [to, inp] = e.to.split('.');
    const a = await centre(handle(from, 'right', out)), b = await centre(handle(to, 'left', inp));
    const before = await page.locator('.react-flow__edge').count();
    await page.mouse.move(a.x, a.y);
    await page.mouse.down();
    await page.mouse.move((a.x + b.x) / 2, (a.y + b.y) / 2, { steps: 5 });
    await page.mouse.move(b.x, b.y, { steps: 5 });
    await page.mouse.up();
    await page.waitForFunction((n) => document.querySelectorAll('.react-flow__edge').length === n + 1, before, { timeout: 5000 })
      .catch(async () => {
        const shot = join(ARTEFACTS, 'build_hand_ar-failed.png');
        await page.screenshot({ path: shot });
        assert.fail(`the edge ${e.from} -> ${e.to} was not made (screenshot ${shot})`);
      });
  }
  await page.locator('[data-problems="0"]').waitFor({ timeout: 20000 }).catch(async () => {
    await page.locator('.mxr-problems-head').click();
    assert.fail(`the built graph has problems:\n${await page.locator('.mxr-problems-list').innerText()}`);
  });
  await page.locator('[data-action="layout"]').click();

  // Save as a new file beside the scenes, in the canonical layout.
  await page.locator('[data-action="save"]').click();
  await page.locator('[data-save-as]').fill('hand_ar.json');
  await page.locator('.mxr-dialog button[type="submit"]').click();
  await page.locator('[data-file="hand_ar.json"]').waitFor();
  const saved = JSON.parse(readFileSync(server.file, 'utf8'));
  assert.equal(saved.name, shipped.name);
  assert.deepEqual(saved.partitions.vision.threads, shipped.partitions.vision.threads);
  assert.equal(saved.partitions.main.main_thread, true);
  // What a node means: a param typed in at its default value is left out, as unset.
  const api = await (await fetch(`${server.url}api/nodes`)).json();
  const specs = new Map([...api.types, ...api.parts].map((t) => [t.type, t]));  // hand is graphs/parts/hand.json
  const meaning = (n) => {
    const params = {};
    for (const p of specs.get(n.type).params) params[p.name] = n.params && p.name in n.params ? n.params[p.name] : p.default;
    return { id: n.id, type: n.type, partition: n.partition, params };
  };
  assert.deepEqual(saved.nodes.map(meaning), shipped.nodes.map(meaning));
  const edge = (e) => `${e.from} -> ${e.to}`;
  assert.deepEqual(saved.edges.map(edge).sort(), shipped.edges.map(edge).sort());
  assert.ok(saved.nodes.every((n) => Array.isArray(n.ui.pos)), 'every node has its position');

  // Run it, 20 frames.
  await page.locator('input[placeholder="frames"]').fill('20');
  await page.locator('[data-action="run"]').click();
  await page.locator('.mxr-state', { hasText: 'done · 20 frames' }).waitFor({ timeout: 60000 });
  assert.deepEqual(consoleErrors, []);
});
