// The graph document and the loader's rules, in the browser.
//
// The document is the graph file's JSON as it was read: every edit returns a new
// document that differs only where the user changed something, so that saving an
// unchanged graph writes the bytes it was read from (the server formats it canonically,
// runtime/graph_format.hpp). Keys keep their order; new ones go at the end.
//
// The connection rules are runtime/port_types.cpp's and runtime/graph.cpp's: a type
// connects to itself and to its parents (a mask goes where an image.gray8 goes), `any`
// connects to everything and takes the type of what feeds its node, an output typed by
// an enum param has the type that param picks, an input takes one edge, and a cycle
// needs a delay node in it.

export const ANY = 'any';

// A graph file used as a node: "graph:parts/hand.json", the file relative to the open
// file's folder. The server describes the node it makes as it describes a C++ node, or
// gives `error` (why the file makes no node) and no ports.
export const GRAPH_PREFIX = 'graph:';
export const isGraphType = (type) => typeof type === 'string' && type.startsWith(GRAPH_PREFIX);

// /api/nodes -> {types: Map type -> spec, parents: Map type -> parent}; the graph files of
// the folder that are meant as nodes are types too.
export function makeCatalog(api) {
  const types = new Map([...api.types, ...(api.parts || [])].map((t) => [t.type, t]));
  const parents = new Map(api.port_types.map((p) => [p.name, p.parent || '']));
  return { types, parents, portTypes: api.port_types };
}

// The catalogue with the graph:FILE nodes a validation described ({type: spec}); the same
// catalogue when it already holds them as they are.
export function withParts(catalog, parts) {
  const changed = Object.entries(parts || {}).filter(([type, p]) => JSON.stringify(catalog.types.get(type)) !== JSON.stringify(p));
  if (!changed.length) return catalog;
  const types = new Map(catalog.types);
  for (const [type, p] of changed) types.set(type, p);
  return { ...catalog, types };
}

export function compatible(catalog, from, to) {
  if (from === ANY || to === ANY) return true;
  for (let t = from, guard = 0; t && guard < 64; t = catalog.parents.get(t) || '', ++guard) if (t === to) return true;
  return false;
}

export function area(type) {
  if (isGraphType(type)) return 'graphs';
  const dot = type.indexOf('.');
  return dot < 0 ? type : type.slice(0, dot);
}

// A type's name within its area: "block_match", "parts/hand.json".
export function shortName(type) {
  if (isGraphType(type)) return type.slice(GRAPH_PREFIX.length);
  const dot = type.indexOf('.');
  return dot < 0 ? type : type.slice(dot + 1);
}

export function parseEndpoint(s) {
  if (typeof s !== 'string') return null;
  const dot = s.indexOf('.');
  return dot < 0 ? null : { node: s.slice(0, dot), port: s.slice(dot + 1) };
}

export function nodeIndex(doc, id) {
  return (doc.nodes || []).findIndex((n) => n && n.id === id);
}

function paramValue(node, spec, name) {
  const given = node.params && Object.prototype.hasOwnProperty.call(node.params, name) ? node.params[name] : undefined;
  if (given !== undefined) return given;
  const p = spec.params.find((q) => q.name === name);
  return p ? p.default : undefined;
}

// The declared type of an output, with a type_param resolved: `any` stays `any`.
function declaredOutputType(node, spec, port) {
  const out = spec.outputs.find((o) => o.name === port);
  if (!out) return null;
  if (out.type_param && out.type_by_value) {
    const v = paramValue(node, spec, out.type_param);
    if (typeof v === 'string' && out.type_by_value[v]) return out.type_by_value[v];
  }
  return out.type;
}

// Port types as the loader resolves them: {outputType(id, port), inputType(id, port)},
// where an `any` output carries the type entering its node's `any` inputs.
export function resolveTypes(doc, catalog) {
  const byId = new Map();
  for (const n of doc.nodes || []) if (n && typeof n.id === 'string' && catalog.types.has(n.type)) byId.set(n.id, n);
  const edges = [];
  for (const e of doc.edges || []) {
    const from = parseEndpoint(e && e.from), to = parseEndpoint(e && e.to);
    if (from && to && byId.has(from.node) && byId.has(to.node)) edges.push({ from, to });
  }
  const fed = new Map();
  const outType = (ep) => {
    const n = byId.get(ep.node);
    const t = declaredOutputType(n, catalog.types.get(n.type), ep.port);
    return t === ANY ? fed.get(ep.node) || ANY : t;
  };
  const inType = (ep) => {
    const n = byId.get(ep.node);
    const i = n && catalog.types.get(n.type).inputs.find((p) => p.name === ep.port);
    return i ? i.type : null;
  };
  for (let changed = true, guard = 0; changed && guard < 1000; ++guard) {
    changed = false;
    for (const e of edges) {
      const t = outType(e.from);
      if (t && inType(e.to) === ANY && t !== ANY && !fed.has(e.to.node)) {
        fed.set(e.to.node, t);
        changed = true;
      }
    }
  }
  return {
    outputType: (id, port) => (byId.has(id) ? outType({ node: id, port }) : null),
    inputType: (id, port) => (byId.has(id) ? inType({ node: id, port }) : null),
  };
}

// Why connecting output `from` (node id, port) to input `to` is refused, or '' when the
// loader would accept it.
export function connectionProblem(doc, catalog, from, to) {
  const types = resolveTypes(doc, catalog);
  const out = types.outputType(from.node, from.port), inp = types.inputType(to.node, to.port);
  if (!out) return `${from.node} has no output '${from.port}'`;
  if (!inp) return `${to.node} has no input '${to.port}'`;
  if (!compatible(catalog, out, inp))
    return `type mismatch: ${from.node}.${from.port} gives '${out}', ${to.node}.${to.port} expects '${inp}'`;
  const target = `${to.node}.${to.port}`;
  if ((doc.edges || []).some((e) => e && e.to === target)) return `input ${target} is already connected; an input takes one edge`;
  const fromDelay = catalog.types.get((doc.nodes || [])[nodeIndex(doc, from.node)]?.type)?.delay;
  if (!fromDelay && (from.node === to.node || reaches(doc, catalog, to.node, from.node)))
    return `the edge would close a cycle ${to.node} -> ... -> ${from.node} -> ${to.node} with no delay node in it`;
  return '';
}

// True when `start` reaches `goal` along edges that leave no delay node (the loader's
// cycle check leaves those out).
function reaches(doc, catalog, start, goal) {
  const delay = new Set((doc.nodes || []).filter((n) => n && catalog.types.get(n.type)?.delay).map((n) => n.id));
  const next = new Map();
  for (const e of doc.edges || []) {
    const a = parseEndpoint(e && e.from), b = parseEndpoint(e && e.to);
    if (!a || !b || delay.has(a.node)) continue;
    if (!next.has(a.node)) next.set(a.node, []);
    next.get(a.node).push(b.node);
  }
  const seen = new Set([start]), stack = [start];
  while (stack.length) {
    const v = stack.pop();
    if (v === goal) return true;
    for (const w of next.get(v) || []) if (!seen.has(w)) seen.add(w), stack.push(w);
  }
  return false;
}

// ---- edits: each returns a new document ----

const clone = (v) => (v === undefined ? v : JSON.parse(JSON.stringify(v)));

export function newGraph(name) {
  return {
    $schema: '../schemas/graph.schema.json',
    format: 'mxr.graph',
    version: 1,
    name,
    partitions: { vision: { threads: 2 } },
    nodes: [],
    edges: [],
  };
}

export function uniqueId(doc, base) {
  const ids = new Set((doc.nodes || []).map((n) => n && n.id));
  const clean = base.replace(/[^A-Za-z0-9_-]/g, '_') || 'node';
  if (!ids.has(clean)) return clean;
  for (let i = 2; ; ++i) if (!ids.has(`${clean}_${i}`)) return `${clean}_${i}`;
}

export function addNode(doc, type, pos, partition) {
  const d = clone(doc);
  // A graph file's node is named after the file: graph:parts/hand.json -> hand.
  const id = uniqueId(d, isGraphType(type) ? shortName(type).replace(/^.*\//, '').replace(/\.json$/, '') : shortName(type));
  const node = { id, type };
  if (partition) node.partition = partition;
  node.ui = { pos: [Math.round(pos[0]), Math.round(pos[1])] };
  (d.nodes ||= []).push(node);
  return { doc: d, id };
}

export function removeNodes(doc, ids) {
  const gone = new Set(ids);
  const d = clone(doc);
  d.nodes = (d.nodes || []).filter((n) => !(n && gone.has(n.id)));
  if (d.edges)
    d.edges = d.edges.filter((e) => {
      const a = parseEndpoint(e && e.from), b = parseEndpoint(e && e.to);
      return !(a && gone.has(a.node)) && !(b && gone.has(b.node));
    });
  if (d.ui && Array.isArray(d.ui.groups))
    for (const g of d.ui.groups) if (g && Array.isArray(g.nodes)) g.nodes = g.nodes.filter((id) => !gone.has(id));
  return d;
}

export function removeEdges(doc, indices) {
  const gone = new Set(indices);
  const d = clone(doc);
  d.edges = (d.edges || []).filter((_, i) => !gone.has(i));
  return d;
}

export function addEdge(doc, from, to) {
  const d = clone(doc);
  (d.edges ||= []).push({ from: `${from.node}.${from.port}`, to: `${to.node}.${to.port}` });
  return d;
}

export function moveNodes(doc, positions) {
  const d = clone(doc);
  for (const n of d.nodes || []) {
    const p = n && positions.get(n.id);
    if (!p) continue;
    const pos = [Math.round(p[0]), Math.round(p[1])];
    if (n.ui && Array.isArray(n.ui.pos) && n.ui.pos[0] === pos[0] && n.ui.pos[1] === pos[1]) continue;
    n.ui = { ...(n.ui || {}), pos };
  }
  return d;
}

export function setNodeField(doc, index, key, value) {
  const d = clone(doc);
  const n = d.nodes[index];
  if (value === undefined) delete n[key];
  else n[key] = value;
  return d;
}

export function setParam(doc, index, name, value) {
  const d = clone(doc);
  const n = d.nodes[index];
  if (value === undefined) {
    if (n.params) delete n.params[name];
    if (n.params && Object.keys(n.params).length === 0) delete n.params;
  } else {
    // `params` goes after type / partition when the node had none.
    if (!n.params) {
      const rebuilt = {};
      for (const [k, v] of Object.entries(n)) {
        if (k === 'ui' || k === 'doc') rebuilt.params = {};
        rebuilt[k] = v;
      }
      rebuilt.params ||= {};
      d.nodes[index] = rebuilt;
      rebuilt.params[name] = value;
    } else {
      n.params[name] = value;
    }
  }
  return d;
}

// Renames a node and every edge and group that names it.
export function renameNode(doc, index, id) {
  const d = clone(doc);
  const old = d.nodes[index].id;
  d.nodes[index].id = id;
  for (const e of d.edges || []) {
    for (const side of ['from', 'to']) {
      const ep = parseEndpoint(e[side]);
      if (ep && ep.node === old) e[side] = `${id}.${ep.port}`;
    }
  }
  if (d.ui && Array.isArray(d.ui.groups))
    for (const g of d.ui.groups) if (g && Array.isArray(g.nodes)) g.nodes = g.nodes.map((n) => (n === old ? id : n));
  return d;
}

export function setEdgeQueue(doc, index, queue) {
  const d = clone(doc);
  const e = d.edges[index];
  if (!queue || Object.keys(queue).length === 0) delete e.queue;
  else e.queue = queue;
  return d;
}

export function setTop(doc, key, value) {
  const d = clone(doc);
  if (value === undefined) delete d[key];
  else d[key] = value;
  return d;
}

export function setUi(doc, key, value) {
  const d = clone(doc);
  d.ui ||= {};
  d.ui[key] = value;
  return d;
}

// Positions a graph lays out itself: every node lacks ui.pos.
export function hasPositions(doc) {
  return (doc.nodes || []).some((n) => n && n.ui && Array.isArray(n.ui.pos));
}

// ---- loader problems, by where they point ----

// {global: [], nodes: Map index -> {all: [], fields: Map key -> []}, edges: Map index -> []}
export function placeProblems(errors) {
  const out = { global: [], nodes: new Map(), edges: new Map() };
  for (const e of errors) {
    const m = /^\/(nodes|edges)\/(\d+)(?:\/(.*))?$/.exec(e.pointer || '');
    if (m && m[1] === 'nodes') {
      const i = Number(m[2]);
      if (!out.nodes.has(i)) out.nodes.set(i, { all: [], fields: new Map() });
      const slot = out.nodes.get(i);
      slot.all.push(e);
      const key = m[3] ? m[3].split('/').slice(0, 2).join('/') : '';
      if (!slot.fields.has(key)) slot.fields.set(key, []);
      slot.fields.get(key).push(e);
    } else if (m && m[1] === 'edges') {
      const i = Number(m[2]);
      if (!out.edges.has(i)) out.edges.set(i, []);
      out.edges.get(i).push(e);
    } else {
      out.global.push(e);
    }
  }
  return out;
}
