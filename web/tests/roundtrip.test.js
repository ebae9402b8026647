// Every shipped graph, read by the editor's way (JSON.parse), written back its way
// (JSON.stringify, PUT), is byte-identical on disk: the browser's numbers and strings
// survive the server's canonical layout.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { readdirSync, readFileSync, statSync } from 'node:fs';
import { join, relative } from 'node:path';
import { REPO, serve } from './serve.js';

function shippedGraphs(dir = join(REPO, 'graphs')) {
  return readdirSync(dir).flatMap((name) => {
    const p = join(dir, name);
    if (statSync(p).isDirectory()) return shippedGraphs(p);
    return name.endsWith('.json') ? [relative(REPO, p)] : [];
  });
}

test('open and save every shipped graph unchanged: the same bytes', { timeout: 120000 }, async () => {
  const graphs = shippedGraphs();
  assert.ok(graphs.length >= 4, `found ${graphs.length} graphs`);
  for (const graph of graphs) {
    const s = await serve(graph);
    try {
      const original = readFileSync(s.file, 'utf8');
      const got = await fetch(`${s.url}api/graph`);
      assert.equal(await got.text(), original, graph);
      const put = await fetch(`${s.url}api/graph`, {
        method: 'PUT',
        headers: { 'X-MXR-Token': s.token, 'Content-Type': 'application/json' },
        body: JSON.stringify(JSON.parse(original)),
      });
      assert.equal(put.status, 200, graph);
      assert.equal(readFileSync(s.file, 'utf8'), original, `${graph} changed on a save without edits`);
    } finally {
      await s.stop();
    }
  }
});
