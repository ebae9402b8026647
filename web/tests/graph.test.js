// The editor's document edits and connection rules (src/graph.js), without a browser.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import * as G from '../src/graph.js';

const port = (name, type, extra = {}) => ({ name, type, doc: '', required: true, sync: 'seq', ...extra });
const catalog = G.makeCatalog({
  port_types: [
    { name: 'image', parent: null },
    { name: 'image.gray8', parent: 'image' },
    { name: 'image.bgr8', parent: 'image' },
    { name: 'mask', parent: 'image.gray8' },
    { name: 'disparity', parent: null },
    { name: 'int', parent: null },
  ],
  types: [
    { type: 'source.cam', doc: '', inputs: [], outputs: [port('image', 'image.bgr8')], params: [] },
    {
      type: 'source.images',
      doc: '',
      inputs: [],
      outputs: [{ ...port('image', 'image.bgr8'), type_param: 'format', type_by_value: { bgr8: 'image.bgr8', gray8: 'image.gray8', disparity: 'disparity' } }],
      params: [{ name: 'format', type: 'enum', default: 'bgr8', enum: ['bgr8', 'gray8', 'disparity'] }],
    },
    { type: 'extract.colour', doc: '', inputs: [port('image', 'image.bgr8')], outputs: [port('mask', 'mask')], params: [] },
    { type: 'morph.open', doc: '', inputs: [port('mask', 'mask')], outputs: [port('mask', 'mask')], params: [] },
    { type: 'util.gray', doc: '', inputs: [port('image', 'image.gray8')], outputs: [port('image', 'image.gray8')], params: [] },
    { type: 'util.pass', doc: '', inputs: [port('in', 'any')], outputs: [port('out', 'any')], params: [] },
    { type: 'util.delay', doc: '', delay: true, inputs: [port('in', 'any')], outputs: [port('out', 'any')], params: [] },
    { type: 'sink.count', doc: '', inputs: [port('in', 'int')], outputs: [], params: [] },
  ],
});

const doc = (nodes, edges = []) => ({ format: 'mxr.graph', version: 1, nodes, edges });
const n = (id, type, extra = {}) => ({ id, type, ...extra });

test('types connect to themselves and their parents, not to their children or strangers', () => {
  assert.equal(G.compatible(catalog, 'mask', 'image.gray8'), true);
  assert.equal(G.compatible(catalog, 'mask', 'image'), true);
  assert.equal(G.compatible(catalog, 'image.gray8', 'mask'), false);
  assert.equal(G.compatible(catalog, 'image.bgr8', 'image.gray8'), false);
  assert.equal(G.compatible(catalog, 'disparity', 'any'), true);
  assert.equal(G.compatible(catalog, 'any', 'int'), true);
});

test('connectionProblem: the loader\'s message for a type mismatch, empty when it connects', () => {
  const d = doc([n('cam', 'source.cam'), n('colour', 'extract.colour'), n('clean', 'morph.open'), n('gray', 'util.gray')]);
  assert.equal(G.connectionProblem(d, catalog, { node: 'cam', port: 'image' }, { node: 'colour', port: 'image' }), '');
  assert.equal(G.connectionProblem(d, catalog, { node: 'colour', port: 'mask' }, { node: 'gray', port: 'image' }), '');
  assert.equal(
    G.connectionProblem(d, catalog, { node: 'cam', port: 'image' }, { node: 'clean', port: 'mask' }),
    "type mismatch: cam.image gives 'image.bgr8', clean.mask expects 'mask'",
  );
});

test('an output typed by an enum param has the type its value picks', () => {
  const d = doc([n('gt', 'source.images', { params: { format: 'disparity' } }), n('colour', 'extract.colour'), n('gray', 'util.gray')]);
  assert.match(G.connectionProblem(d, catalog, { node: 'gt', port: 'image' }, { node: 'colour', port: 'image' }), /gives 'disparity'/);
  const g = doc([n('gt', 'source.images', { params: { format: 'gray8' } }), n('gray', 'util.gray')]);
  assert.equal(G.connectionProblem(g, catalog, { node: 'gt', port: 'image' }, { node: 'gray', port: 'image' }), '');
  const dflt = doc([n('gt', 'source.images'), n('colour', 'extract.colour')]);
  assert.equal(G.connectionProblem(dflt, catalog, { node: 'gt', port: 'image' }, { node: 'colour', port: 'image' }), '');
});

test('an `any` output carries the type that feeds its node', () => {
  const d = doc([n('cam', 'source.cam'), n('pass', 'util.pass'), n('count', 'sink.count'), n('colour', 'extract.colour')], [
    { from: 'cam.image', to: 'pass.in' },
  ]);
  assert.equal(G.resolveTypes(d, catalog).outputType('pass', 'out'), 'image.bgr8');
  assert.match(G.connectionProblem(d, catalog, { node: 'pass', port: 'out' }, { node: 'count', port: 'in' }), /gives 'image.bgr8'/);
  assert.equal(G.connectionProblem(d, catalog, { node: 'pass', port: 'out' }, { node: 'colour', port: 'image' }), '');
  // Unfed, it is `any` and connects anywhere.
  const unfed = doc([n('pass', 'util.pass'), n('count', 'sink.count')]);
  assert.equal(G.connectionProblem(unfed, catalog, { node: 'pass', port: 'out' }, { node: 'count', port: 'in' }), '');
});

test('an input takes one edge; a cycle needs a delay', () => {
  const d = doc([n('a', 'morph.open'), n('b', 'morph.open'), n('c', 'morph.open'), n('d', 'util.delay')], [{ from: 'a.mask', to: 'b.mask' }]);
  assert.match(G.connectionProblem(d, catalog, { node: 'c', port: 'mask' }, { node: 'b', port: 'mask' }), /already connected/);
  assert.match(G.connectionProblem(d, catalog, { node: 'b', port: 'mask' }, { node: 'a', port: 'mask' }), /cycle/);
  assert.match(G.connectionProblem(d, catalog, { node: 'c', port: 'mask' }, { node: 'c', port: 'mask' }), /cycle/);
  const through = doc([n('a', 'morph.open'), n('b', 'morph.open'), n('d', 'util.delay')], [
    { from: 'a.mask', to: 'b.mask' },
    { from: 'b.mask', to: 'd.in' },
  ]);
  assert.equal(G.connectionProblem(through, catalog, { node: 'd', port: 'out' }, { node: 'a', port: 'mask' }), '');
});

test('edits change only what they are about and keep key order', () => {
  const d = doc([n('cam', 'source.cam', { partition: 'vision', ui: { pos: [1, 2] }, doc: 'x' }), n('colour', 'extract.colour')], [
    { from: 'cam.image', to: 'colour.image' },
  ]);
  const before = JSON.stringify(d);
  const p = G.setParam(d, 0, 'fps', 30);
  assert.equal(JSON.stringify(d), before, 'the old document is untouched');
  assert.deepEqual(Object.keys(p.nodes[0]), ['id', 'type', 'partition', 'params', 'ui', 'doc']);
  assert.equal(JSON.stringify(G.setParam(p, 0, 'fps', undefined)), before);
  const moved = G.moveNodes(d, new Map([['cam', [1.4, 2.2]]]));
  assert.equal(moved.nodes[0].ui.pos.join(), '1,2');
  const renamed = G.renameNode(d, 0, 'left');
  assert.equal(renamed.edges[0].from, 'left.image');
  const removed = G.removeNodes(d, ['cam']);
  assert.equal(removed.nodes.length, 1);
  assert.equal(removed.edges.length, 0);
  const { doc: added, id } = G.addNode(d, 'extract.colour', [10.6, 20.2], 'vision');
  assert.equal(id, 'colour_2');
  assert.deepEqual(added.nodes[2], { id: 'colour_2', type: 'extract.colour', partition: 'vision', ui: { pos: [11, 20] } });
});

test('placeProblems: node fields, edges and the rest', () => {
  const placed = G.placeProblems([
    { pointer: '/nodes/2/params/num_disparities', node: 'bm', message: 'must be a multiple of 16 (got 60)' },
    { pointer: '/nodes/2', node: 'bm', message: "required input 'left' is not connected" },
    { pointer: '/edges/1/to', node: 'bm', message: 'already connected' },
    { pointer: '/version', node: null, message: 'expected version 1' },
  ]);
  assert.equal(placed.nodes.get(2).all.length, 2);
  assert.equal(placed.nodes.get(2).fields.get('params/num_disparities')[0].message, 'must be a multiple of 16 (got 60)');
  assert.equal(placed.nodes.get(2).fields.get('').length, 1);
  assert.equal(placed.edges.get(1).length, 1);
  assert.equal(placed.global.length, 1);
});

test('graph files as nodes: typed like any node, in the "graphs" area, named after the file', () => {
  const hand = {
    type: 'graph:parts/hand.json',
    doc: 'the hand',
    inputs: [port('image', 'image.bgr8'), port('disparity', 'disparity')],
    outputs: [port('mask', 'mask')],
    params: [{ name: 'h_min', type: 'int', default: 0, min: 0, max: 179 }],
  };
  const broken = { type: 'graph:parts/broken.json', doc: '', inputs: [], outputs: [], params: [], error: 'no node nobody' };
  const withHand = G.makeCatalog({ port_types: [...catalog.portTypes], types: [...catalog.types.values()], parts: [hand] });
  assert.equal(G.area(hand.type), 'graphs');
  assert.equal(G.shortName(hand.type), 'parts/hand.json');
  assert.equal(G.shortName('stereo.block_match'), 'block_match');
  const added = G.addNode(doc([]), hand.type, [0, 0]);
  assert.equal(added.id, 'hand');
  const d = doc([n('cam', 'source.cam'), n('hand', hand.type), n('gray', 'util.gray'), n('bad', broken.type)]);
  assert.equal(G.connectionProblem(d, withHand, { node: 'cam', port: 'image' }, { node: 'hand', port: 'image' }), '');
  assert.equal(G.connectionProblem(d, withHand, { node: 'hand', port: 'mask' }, { node: 'gray', port: 'image' }), '');
  assert.equal(
    G.connectionProblem(d, withHand, { node: 'cam', port: 'image' }, { node: 'hand', port: 'disparity' }),
    "type mismatch: cam.image gives 'image.bgr8', hand.disparity expects 'disparity'",
  );
  // A validation adds what it described; the same descriptions leave the catalogue as it is.
  const after = G.withParts(withHand, { [broken.type]: broken, [hand.type]: hand });
  assert.notEqual(after, withHand);
  assert.equal(after.types.get(broken.type).error, 'no node nobody');
  assert.equal(G.withParts(after, { [broken.type]: { ...broken } }), after);
  assert.equal(G.connectionProblem(d, after, { node: 'cam', port: 'image' }, { node: 'bad', port: 'image' }), "bad has no input 'image'");
});
