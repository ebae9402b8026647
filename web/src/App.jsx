// The editor: palette | canvas | inspector and preview, a toolbar above, the loader's
// problems below. The graph document is the one source of truth (graph.js); the canvas
// is drawn from it, every edit is an undoable step, and the loader checks each version.
import { useCallback, useEffect, useMemo, useRef, useState } from 'react';
import {
  Background,
  Controls,
  MiniMap,
  ReactFlow,
  ReactFlowProvider,
  applyNodeChanges,
  useReactFlow,
  useStore,
  useStoreApi,
  useUpdateNodeInternals,
} from '@xyflow/react';
import '@xyflow/react/dist/style.css';
import './styles.css';

import * as api from './api.js';
import * as G from './graph.js';
import { partitionColours } from './colours.js';
import { EditorContext } from './context.js';
import { QueueEdge } from './edges.jsx';
import { useHistory } from './history.js';
import { Inspector } from './Inspector.jsx';
import { layout } from './layout.js';
import { CommentNode, GraphNode, HullNode } from './nodes.jsx';
import { Palette } from './Palette.jsx';
import { Preview } from './Preview.jsx';

const nodeTypes = { mxr: GraphNode, comment: CommentNode, hull: HullNode };
const edgeTypes = { queue: QueueEdge };
const VALIDATE_DELAY_MS = 200;

export default function App() {
  return (
    <ReactFlowProvider>
      <Editor />
    </ReactFlowProvider>
  );
}

// Boxes around the nodes of each partition (filled) and each `ui` group (dashed).
function hulls(doc, rfNodes, colours) {
  const boxes = new Map(rfNodes.filter((n) => n.type === 'mxr').map((n) => [n.id, n]));
  const box = (ids, pad, top) => {
    let x0 = Infinity, y0 = Infinity, x1 = -Infinity, y1 = -Infinity;
    for (const id of ids) {
      const n = boxes.get(id);
      if (!n) continue;
      const w = n.measured?.width ?? 172, h = n.measured?.height ?? 100;
      x0 = Math.min(x0, n.position.x);
      y0 = Math.min(y0, n.position.y);
      x1 = Math.max(x1, n.position.x + w);
      y1 = Math.max(y1, n.position.y + h);
    }
    if (x0 === Infinity) return null;
    return { x: x0 - pad, y: y0 - pad - top, width: x1 - x0 + 2 * pad, height: y1 - y0 + 2 * pad + top };
  };
  const out = [];
  const declared = doc.partitions && typeof doc.partitions === 'object' ? doc.partitions : {};
  const members = new Map();
  for (const n of doc.nodes || []) {
    if (!n || !boxes.has(n.id)) continue;
    const p = typeof n.partition === 'string' ? n.partition : 'default';
    if (!members.has(p)) members.set(p, []);
    members.get(p).push(n.id);
  }
  if (Object.keys(declared).length > 0 || members.size > 1) {
    for (const [name, ids] of members) {
      const b = box(ids, 18, 22);
      if (!b) continue;
      const p = declared[name] || {};
      const what = p.main_thread ? 'main thread' : p.threads ? `${p.threads} thread${p.threads > 1 ? 's' : ''}` : 'one thread per core';
      out.push({
        id: `hull:partition:${name}`,
        type: 'hull',
        position: { x: b.x, y: b.y },
        data: { kind: 'partition', label: `${name} · ${what}`, colour: colours.get(name) || '#7b8494', width: b.width, height: b.height },
        width: b.width,
        height: b.height,
        selectable: false,
        draggable: false,
        connectable: false,
        focusable: false,
        deletable: false,
      });
    }
  }
  const groups = doc.ui && Array.isArray(doc.ui.groups) ? doc.ui.groups : [];
  groups.forEach((g, i) => {
    if (!g || !Array.isArray(g.nodes)) return;
    const b = box(g.nodes, 34, 30);
    if (!b) return;
    out.push({
      id: `hull:group:${i}`,
      type: 'hull',
      position: { x: b.x, y: b.y },
      data: { kind: 'group', label: g.name || `group ${i + 1}`, colour: '#c9d1e0', width: b.width, height: b.height },
      width: b.width,
        height: b.height,
      selectable: false,
      draggable: false,
      connectable: false,
      focusable: false,
      deletable: false,
    });
  });
  // Under the nodes and edges (z -1 and below; lower is hidden by the pane), groups under
  // partitions, and a smaller partition above a larger one so that both stay visible.
  const area = (h) => h.data.width * h.data.height;
  const partitions = out.filter((h) => h.data.kind === 'partition').sort((a, b) => area(b) - area(a));
  partitions.forEach((h, i) => (h.zIndex = Math.min(-1, -3 + i)));
  for (const h of out) if (h.data.kind === 'group') h.zIndex = -4;
  return out;
}

// A graph:FILE node runs as its file's nodes, ID/INNER: its stats are theirs together, the
// rate of the slowest, the latencies summed (the time a packet spends in them one after
// the other at most), drops and errors summed.
function partStats(nodeStats, id) {
  const inner = Object.entries(nodeStats).filter(([k]) => k.startsWith(`${id}/`)).map(([, v]) => v);
  if (!inner.length) return null;
  const sum = (key) => inner.reduce((a, v) => a + (v[key] || 0), 0);
  const min = (key) => Math.min(...inner.map((v) => v[key] || 0));
  return { fired: min('fired'), dropped: sum('dropped'), errors: sum('errors'), p50_ms: sum('p50_ms'), p99_ms: sum('p99_ms'), fps: min('fps'), inner: inner.length };
}

// React Flow draws an edge, and starts a drag from a port, only once both nodes have handle
// bounds. A node re-adopted while its size was known but before our state held it keeps the
// size and loses the bounds (xyflow issue 4888), and nothing measures it again since its size
// does not change: on a slow machine every edge stayed off the canvas. Measure such nodes.
const unboundIds = (s) => {
  const ids = [];
  for (const n of s.nodeLookup.values())
    if (n.measured?.width != null && n.measured?.height != null && !n.internals.handleBounds) ids.push(n.id);
  return ids.join('\n');
};

function HandleBoundsGuard() {
  const unbound = useStore(unboundIds);
  const updateNodeInternals = useUpdateNodeInternals();
  useEffect(() => {
    if (unbound) updateNodeInternals(unbound.split('\n'));
  }, [unbound, updateNodeInternals]);
  return null;
}

function Editor() {
  const rf = useReactFlow();
  const store = useStoreApi();
  const [boot, setBoot] = useState({ state: 'loading' });
  const { doc, commit, reset, undo, redo, canUndo, canRedo } = useHistory(null);
  const [saved, setSaved] = useState(null);
  const [file, setFile] = useState(null);
  const [errors, setErrors] = useState([]);
  const [viewPos, setViewPos] = useState(() => new Map());
  const [rfNodes, setRfNodes] = useState([]);
  const [selectedEdges, setSelectedEdges] = useState(() => new Set());
  const [selection, setSelection] = useState(null);
  const [preview, setPreview] = useState(null);
  const [run, setRun] = useState({ state: 'idle', run: 0 });
  const [stats, setStats] = useState(null);
  const [lastEnd, setLastEnd] = useState(null);
  const [frames, setFrames] = useState('');
  const [overrides, setOverrides] = useState('');
  const [toast, setToast] = useState(null);
  const [saveAs, setSaveAs] = useState(null);
  const [showProblems, setShowProblems] = useState(false);
  const [files, setFiles] = useState([]);
  const validateSeq = useRef(0);
  // The node types: the server's, with the graph:FILE nodes each validation describes.
  const [catalog, setCatalog] = useState(null);
  const ready = catalog !== null;

  const say = useCallback((text, kind = 'info') => {
    setToast({ text, kind, at: Date.now() });
  }, []);
  useEffect(() => {
    if (!toast) return undefined;
    const t = setTimeout(() => setToast(null), toast.kind === 'error' ? 7000 : 3500);
    return () => clearTimeout(t);
  }, [toast]);

  // Load the node catalogue and the open file.
  useEffect(() => {
    (async () => {
      try {
        const [session, nodes] = await Promise.all([api.getSession(), api.getNodes()]);
        const text = session.file ? await api.getGraph() : null;  // no file open: a new graph
        const cat = G.makeCatalog(nodes);
        let d;
        if (text == null) {
          d = G.newGraph('untitled');
        } else {
          try {
            d = JSON.parse(text);
          } catch (e) {
            setBoot({ state: 'error', error: `${session.file} is not JSON (${e.message}); graphrun validate ${session.file} says where.` });
            return;
          }
          if (!d || typeof d !== 'object' || Array.isArray(d) || !Array.isArray(d.nodes)) {
            setBoot({ state: 'error', error: `${session.file} is not a graph file: no "nodes" array.` });
            return;
          }
        }
        reset(d);
        setSaved(text == null ? null : JSON.stringify(d));
        setFile(session.file);
        if (!G.hasPositions(d) && d.nodes.length) setViewPos(await layout(d, cat));
        setCatalog(cat);
        setBoot({ state: 'ready', session });
        // For the path fields' suggestions only: the editor works without them.
        api.getFiles().then(setFiles, () => setFiles([]));
        setTimeout(() => rf.fitView({ padding: 0.12 }), 50);
      } catch (e) {
        setBoot({ state: 'error', error: `cannot reach graphrun serve: ${e.message}` });
      }
    })();
  }, [reset, rf]);

  // The loader checks every version, a moment after the last edit.
  useEffect(() => {
    if (!doc || !ready) return undefined;
    const seq = ++validateSeq.current;
    const t = setTimeout(() => {
      api
        .validate(doc)
        .then(({ errors: errs, parts }) => {
          if (seq !== validateSeq.current) return;
          setErrors(errs);
          setCatalog((c) => G.withParts(c, parts));
        })
        .catch((e) => seq === validateSeq.current && setErrors([{ pointer: '', node: null, message: `validation failed: ${e.message}` }]));
    }, VALIDATE_DELAY_MS);
    return () => clearTimeout(t);
  }, [doc, ready]);

  // Run state and stats, pushed by the server.
  useEffect(() => {
    const es = new EventSource('/api/events');
    es.addEventListener('state', (ev) => {
      const s = JSON.parse(ev.data);
      setRun(s);
      if (s.state === 'running') setLastEnd(null);
    });
    es.addEventListener('stats', (ev) => setStats(JSON.parse(ev.data)));
    es.addEventListener('end', (ev) => {
      const end = JSON.parse(ev.data);
      setLastEnd(end);
      if (end.error) setToast({ text: `run failed: ${end.error}`, kind: 'error', at: Date.now() });
    });
    return () => es.close();
  }, []);

  const types = useMemo(() => (doc && catalog ? G.resolveTypes(doc, catalog) : null), [doc, catalog]);
  const placed = useMemo(() => G.placeProblems(errors), [errors]);
  const colours = useMemo(() => (doc ? partitionColours(doc) : new Map()), [doc]);
  const edit = useCallback((fn) => commit(fn), [commit]);

  // Canvas nodes from the document, keeping what React Flow measured and selected.
  useEffect(() => {
    if (!doc || !catalog) return;
    const nodeStats = stats && stats.nodes ? stats.nodes : null;
    const edgeProblems = new Map();
    for (const list of placed.edges.values())
      for (const p of list) if (p.node) edgeProblems.set(p.node, [...(edgeProblems.get(p.node) || []), p]);
    // What React Flow measured, even where its change has not reached our state yet: a node
    // given back without it is re-adopted without its handle bounds.
    const measuredOf = (before, id) => {
      if (before && before.measured) return before.measured;
      const m = store.getState().nodeLookup.get(id)?.measured;
      return m && m.width != null && m.height != null ? m : undefined;
    };
    setRfNodes((prev) => {
      const old = new Map(prev.map((n) => [n.id, n]));
      const seen = new Set();
      const out = [];
      (doc.nodes || []).forEach((n, i) => {
        if (!n || typeof n !== 'object') return;
        const id = typeof n.id === 'string' && n.id && !seen.has(n.id) ? n.id : `#${i}`;
        seen.add(id);
        const before = old.get(id);
        const pos = Array.isArray(n.ui && n.ui.pos)
          ? { x: Number(n.ui.pos[0]) || 0, y: Number(n.ui.pos[1]) || 0 }
          : viewPos.has(n.id)
            ? { x: viewPos.get(n.id)[0], y: viewPos.get(n.id)[1] }
            : { x: 40 + (i % 4) * 280, y: 40 + Math.floor(i / 4) * 220 };
        out.push({
          id,
          type: 'mxr',
          position: before && before.dragging ? before.position : pos,
          selected: before ? before.selected : false,
          dragging: before ? before.dragging : false,
          measured: measuredOf(before, id),
          connectable: !id.startsWith('#'),
          data: {
            node: n,
            index: i,
            spec: catalog.types.get(n.type),
            colour: colours.get(typeof n.partition === 'string' ? n.partition : 'default') || '#7b8494',
            problems: [...((placed.nodes.get(i) || {}).all || []), ...(edgeProblems.get(n.id) || [])],
            stats: nodeStats ? nodeStats[n.id] || partStats(nodeStats, n.id) : null,
            types,
            preview: preview && preview.node === n.id ? preview : null,
          },
        });
      });
      const comments = doc.ui && Array.isArray(doc.ui.comments) ? doc.ui.comments : [];
      comments.forEach((c, i) => {
        if (!c || typeof c !== 'object') return;
        const id = `comment:${i}`;
        const before = old.get(id);
        const pos = Array.isArray(c.pos) ? { x: Number(c.pos[0]) || 0, y: Number(c.pos[1]) || 0 } : { x: 0, y: -120 };
        out.push({
          id,
          type: 'comment',
          position: before && before.dragging ? before.position : pos,
          selected: before ? before.selected : false,
          measured: measuredOf(before, id),
          connectable: false,
          data: { index: i, text: typeof c.text === 'string' ? c.text : '' },
        });
      });
      return out;
    });
  }, [doc, catalog, placed, stats, viewPos, colours, types, preview, store]);

  const edges = useMemo(() => {
    if (!doc || !catalog) return [];
    const ids = new Set(rfNodes.filter((n) => n.type === 'mxr').map((n) => n.id));
    const specOf = new Map((doc.nodes || []).filter((n) => n && ids.has(n.id)).map((n) => [n.id, catalog.types.get(n.type)]));
    // An edge into a graph-file node's input feeds each inner input it stands for: the
    // fullest of their queues is the edge's.
    const edgeStats = new Map();
    for (const e of stats && stats.edges ? stats.edges : []) {
      const key = `${e.from}->${e.to}`, seen = edgeStats.get(key);
      if (!seen || e.fill / e.capacity > seen.fill / seen.capacity) edgeStats.set(key, e);
    }
    return (doc.edges || []).flatMap((e, j) => {
      const a = G.parseEndpoint(e && e.from), b = G.parseEndpoint(e && e.to);
      if (!a || !b || !specOf.get(a.node) || !specOf.get(b.node)) return [];
      if (!specOf.get(a.node).outputs.some((p) => p.name === a.port) || !specOf.get(b.node).inputs.some((p) => p.name === b.port)) return [];
      return [
        {
          id: `e${j}`,
          source: a.node,
          sourceHandle: a.port,
          target: b.node,
          targetHandle: b.port,
          type: 'queue',
          selected: selectedEdges.has(`e${j}`),
          data: {
            index: j,
            type: types.outputType(a.node, a.port),
            queue: e.queue,
            problems: placed.edges.get(j) || [],
            stats: edgeStats.get(`${e.from}->${e.to}`) || null,
          },
        },
      ];
    });
  }, [doc, catalog, rfNodes, types, placed, stats, selectedEdges]);

  const allNodes = useMemo(() => (doc ? [...hulls(doc, rfNodes, colours), ...rfNodes] : []), [doc, rfNodes, colours]);

  const canConnect = useCallback(
    (from, to) => !!doc && !!catalog && !from.node.startsWith('#') && !to.node.startsWith('#') && G.connectionProblem(doc, catalog, from, to) === '',
    [doc, catalog],
  );
  const isValidConnection = useCallback(
    (c) => canConnect({ node: c.source, port: c.sourceHandle }, { node: c.target, port: c.targetHandle }),
    [canConnect],
  );
  const onConnect = useCallback(
    (c) => edit((d) => G.addEdge(d, { node: c.source, port: c.sourceHandle }, { node: c.target, port: c.targetHandle })),
    [edit],
  );
  const onConnectEnd = useCallback(
    (_, state) => {
      if (state.isValid || !state.toHandle || !state.fromHandle || !doc) return;
      const [out, inp] = state.fromHandle.type === 'source' ? [state.fromHandle, state.toHandle] : [state.toHandle, state.fromHandle];
      if (out.type !== 'source' || inp.type !== 'target') return;
      const why = G.connectionProblem(doc, catalog, { node: out.nodeId, port: out.id }, { node: inp.nodeId, port: inp.id });
      if (why) say(`connection refused: ${why}`, 'error');
    },
    [doc, catalog, say],
  );

  const onNodesChange = useCallback((changes) => setRfNodes((nds) => applyNodeChanges(changes, nds)), []);
  const onEdgesChange = useCallback((changes) => {
    setSelectedEdges((prev) => {
      let next = prev;
      for (const c of changes)
        if (c.type === 'select') {
          if (next === prev) next = new Set(prev);
          if (c.selected) next.add(c.id);
          else next.delete(c.id);
        }
      return next;
    });
  }, []);
  const onSelectionChange = useCallback(({ nodes, edges: es }) => {
    const graphNodes = nodes.filter((n) => n.type === 'mxr');
    if (graphNodes.length === 1) setSelection({ kind: 'node', id: graphNodes[0].data.node.id });
    else if (graphNodes.length === 0 && es.length === 1) setSelection({ kind: 'edge', index: es[0].data.index });
    else setSelection(null);
  }, []);

  const onNodeDragStop = useCallback(
    (_, __, dragged) => {
      const moved = new Map(), comments = new Map();
      for (const n of dragged) {
        if (n.type === 'mxr' && n.data.node.id) moved.set(n.data.node.id, [n.position.x, n.position.y]);
        if (n.type === 'comment') comments.set(n.data.index, [Math.round(n.position.x), Math.round(n.position.y)]);
      }
      edit((d) => {
        let next = moved.size ? G.moveNodes(d, moved) : d;
        if (comments.size) {
          const list = next.ui.comments.map((c, i) => (comments.has(i) ? { ...c, pos: comments.get(i) } : c));
          next = G.setUi(next, 'comments', list);
        }
        return JSON.stringify(next) === JSON.stringify(d) ? d : next;
      });
    },
    [edit],
  );

  const onDelete = useCallback(
    ({ nodes, edges: es }) => {
      const ids = nodes.filter((n) => n.type === 'mxr').map((n) => n.data.node.id);
      const commentIdx = new Set(nodes.filter((n) => n.type === 'comment').map((n) => n.data.index));
      const edgeIdx = es.map((e) => e.data.index);
      if (!ids.length && !commentIdx.size && !edgeIdx.length) return;
      edit((d) => {
        let next = edgeIdx.length ? G.removeEdges(d, edgeIdx) : d;
        if (ids.length) next = G.removeNodes(next, ids);
        if (commentIdx.size) next = G.setUi(next, 'comments', next.ui.comments.filter((_, i) => !commentIdx.has(i)));
        return next;
      });
      setSelectedEdges(new Set());
    },
    [edit],
  );

  const defaultPartition = useCallback(() => {
    const parts = doc && doc.partitions && typeof doc.partitions === 'object' ? Object.entries(doc.partitions) : [];
    const pool = parts.find(([, p]) => p && !p.main_thread);
    return pool ? pool[0] : undefined;
  }, [doc]);

  const addNodeAt = useCallback(
    (type, pos) => {
      let added = null;
      edit((d) => {
        const r = G.addNode(d, type, [pos.x, pos.y], defaultPartition());
        added = r.id;
        return r.doc;
      });
      setTimeout(() => added && setSelection({ kind: 'node', id: added }), 0);
    },
    [edit, defaultPartition],
  );

  const onDrop = useCallback(
    (e) => {
      const type = e.dataTransfer.getData('application/x-mxr-type');
      if (!type) return;
      e.preventDefault();
      addNodeAt(type, rf.screenToFlowPosition({ x: e.clientX, y: e.clientY }));
    },
    [rf, addNodeAt],
  );
  const addInView = useCallback(
    (type) => {
      const el = document.querySelector('.mxr-canvas');
      const r = el.getBoundingClientRect();
      addNodeAt(type, rf.screenToFlowPosition({ x: r.left + r.width / 2 - 86, y: r.top + r.height / 2 - 50 }));
    },
    [rf, addNodeAt],
  );

  const addComment = useCallback(() => {
    const el = document.querySelector('.mxr-canvas');
    const r = el.getBoundingClientRect();
    const p = rf.screenToFlowPosition({ x: r.left + 80, y: r.top + 80 });
    edit((d) => G.setUi(d, 'comments', [...((d.ui && d.ui.comments) || []), { text: 'a note', pos: [Math.round(p.x), Math.round(p.y)] }]));
  }, [rf, edit]);

  const setComment = useCallback(
    (index, text) => edit((d) => G.setUi(d, 'comments', d.ui.comments.map((c, i) => (i === index ? { ...c, text } : c)))),
    [edit],
  );

  const autoLayout = useCallback(async () => {
    const sizes = new Map(rfNodes.filter((n) => n.type === 'mxr' && n.measured).map((n) => [n.data.node.id, n.measured]));
    const pos = await layout(doc, catalog, sizes);
    edit((d) => G.moveNodes(d, pos));
    setTimeout(() => rf.fitView({ padding: 0.12, duration: 300 }), 60);
  }, [doc, catalog, rfNodes, edit, rf]);

  const dirty = doc && saved !== JSON.stringify(doc);
  const save = useCallback(
    async (name) => {
      if (!doc) return;
      if (!file && !name) {
        setSaveAs(`${(doc.name || 'untitled').replace(/[^A-Za-z0-9_-]/g, '_')}.json`);
        return;
      }
      try {
        const r = await api.putGraph(doc, name);
        setFile(r.file);
        setSaved(JSON.stringify(doc));
        setSaveAs(null);
        say(`saved ${r.file} (${r.bytes} bytes)`);
      } catch (e) {
        say(`not saved: ${e.message}`, 'error');
      }
    },
    [doc, file, say],
  );

  const running = run.state === 'running' || run.state === 'stopping';
  const startRun = useCallback(async () => {
    try {
      const sets = overrides.split(/\s+/).filter(Boolean);
      setStats(null);
      await api.run(doc, sets, Number(frames) || 0);
    } catch (e) {
      if (e.errors) setErrors(e.errors);
      say(`not started: ${e.message}`, 'error');
    }
  }, [doc, overrides, frames, say]);
  const stopRun = useCallback(async () => {
    try {
      await api.stop();
    } catch (e) {
      say(`stop: ${e.message}`, 'error');
    }
  }, [say]);

  useEffect(() => {
    const onKey = (e) => {
      const inField = /^(INPUT|TEXTAREA|SELECT)$/.test(e.target.tagName);
      const mod = e.ctrlKey || e.metaKey;
      if (mod && e.key.toLowerCase() === 's') {
        e.preventDefault();
        save();
      } else if (!inField && mod && e.key.toLowerCase() === 'z') {
        e.preventDefault();
        if (e.shiftKey) redo();
        else undo();
      } else if (!inField && mod && e.key.toLowerCase() === 'y') {
        e.preventDefault();
        redo();
      }
    };
    window.addEventListener('keydown', onKey);
    return () => window.removeEventListener('keydown', onKey);
  }, [save, undo, redo]);

  useEffect(() => {
    const warn = (e) => {
      if (dirty) {
        e.preventDefault();
        e.returnValue = '';
      }
    };
    window.addEventListener('beforeunload', warn);
    return () => window.removeEventListener('beforeunload', warn);
  }, [dirty]);

  const context = useMemo(
    () => ({ canConnect, selectPreview: (node, port) => setPreview({ node, port }), setComment, files }),
    [canConnect, setComment, files],
  );

  if (boot.state === 'loading') return <div className="mxr-boot">loading…</div>;
  if (boot.state === 'error') return <div className="mxr-boot error">{boot.error}</div>;

  const previewType = preview && types ? types.outputType(preview.node, preview.port) : null;
  const problemCount = errors.length;
  const elapsed = stats && stats.elapsed_s != null ? `${stats.elapsed_s.toFixed(1)} s` : '';
  return (
    <EditorContext.Provider value={context}>
      <div className="mxr-app">
        <header className="mxr-toolbar">
          <div className="mxr-brand">
            <span className="logo">mxr</span>
            <span className="title">{doc.name || 'untitled'}</span>
            <span className="file mono" data-file={file || ''}>
              {file || 'not saved yet'}
              {dirty && <span className="dirty" title="unsaved changes"> ●</span>}
            </span>
          </div>
          <div className="mxr-tools">
            <button className="mxr-button" onClick={undo} disabled={!canUndo} title="Undo (Ctrl+Z)" data-action="undo">
              ↶ Undo
            </button>
            <button className="mxr-button" onClick={redo} disabled={!canRedo} title="Redo (Ctrl+Shift+Z)" data-action="redo">
              ↷ Redo
            </button>
            <span className="sep" />
            <button className="mxr-button" onClick={autoLayout} title="lay the graph out left to right (elk)" data-action="layout">
              ⇶ Layout
            </button>
            <button className="mxr-button" onClick={addComment} title="add a comment" data-action="comment">
              ✎ Comment
            </button>
            <span className="sep" />
            <button className={`mxr-button${dirty ? ' primary' : ''}`} onClick={() => save()} title="Save (Ctrl+S), in the canonical layout" data-action="save">
              Save
            </button>
          </div>
          <div className="mxr-run">
            <input className="mxr-input tiny" placeholder="frames" value={frames} onChange={(e) => setFrames(e.target.value.replace(/[^0-9]/g, ''))} title="cap every source at N frames (empty: as the graph says)" />
            <input
              className="mxr-input overrides mono"
              placeholder="--set id.param=value …"
              value={overrides}
              onChange={(e) => setOverrides(e.target.value)}
              title="overrides for this run, as graphrun run --set takes them, separated by spaces"
            />
            {!running ? (
              <button className="mxr-button go" onClick={startRun} data-action="run" title="run the graph as it is in the editor">
                ▶ Run
              </button>
            ) : (
              <button className="mxr-button stop" onClick={stopRun} data-action="stop" disabled={run.state === 'stopping'}>
                ■ Stop
              </button>
            )}
            <span className={`mxr-state ${run.state}${lastEnd && lastEnd.error ? ' failed' : ''}`} data-run-state={run.state}>
              {running ? `${run.state} ${elapsed}` : lastEnd ? (lastEnd.error ? 'failed' : `done · ${lastEnd.frames} frames`) : 'idle'}
            </span>
          </div>
        </header>
        <div className="mxr-main">
          <Palette catalog={catalog} onAdd={addInView} />
          <div className="mxr-canvas" onDragOver={(e) => e.preventDefault()} onDrop={onDrop}>
            <ReactFlow
              nodes={allNodes}
              edges={edges}
              nodeTypes={nodeTypes}
              edgeTypes={edgeTypes}
              onNodesChange={onNodesChange}
              onEdgesChange={onEdgesChange}
              onSelectionChange={onSelectionChange}
              onConnect={onConnect}
              onConnectEnd={onConnectEnd}
              isValidConnection={isValidConnection}
              onNodeDragStop={onNodeDragStop}
              onDelete={onDelete}
              deleteKeyCode={['Backspace', 'Delete']}
              colorMode="dark"
              minZoom={0.1}
              maxZoom={2.5}
              proOptions={{ hideAttribution: true }}
              fitView
            >
              <Background gap={24} size={1.2} color="#2a2f3a" />
              <MiniMap pannable zoomable nodeColor={(n) => (n.type === 'mxr' ? n.data.colour : 'transparent')} maskColor="rgba(10,12,16,0.7)" />
              <Controls showInteractive={false} />
              <HandleBoundsGuard />
            </ReactFlow>
            {toast && (
              <div className={`mxr-toast ${toast.kind}`} data-toast>
                {toast.text}
              </div>
            )}
          </div>
          <aside className="mxr-side">
            <Inspector doc={doc} catalog={catalog} selection={selection} select={setSelection} placed={placed} edit={edit} types={types} />
            <Preview target={preview} type={previewType} running={running} runId={run.run} onClose={() => setPreview(null)} />
          </aside>
        </div>
        <footer className={`mxr-problems${problemCount ? ' bad' : ' good'}${showProblems ? ' open' : ''}`} data-problems={problemCount}>
          <button className="mxr-problems-head" onClick={() => setShowProblems(!showProblems)}>
            {problemCount ? `${problemCount} problem${problemCount > 1 ? 's' : ''}` : 'no problems: the loader accepts this graph'}
            {problemCount > 0 && <span className="chev">{showProblems ? '▾' : '▸'}</span>}
            {lastEnd && lastEnd.error && <span className="run-error"> · last run: {lastEnd.error}</span>}
          </button>
          {showProblems && (
            <div className="mxr-problems-list">
              {errors.map((e, i) => (
                <div
                  key={i}
                  className="mxr-problem"
                  onClick={() => {
                    if (!e.node) return;
                    setSelection({ kind: 'node', id: e.node });
                    const n = rfNodes.find((x) => x.id === e.node);
                    if (n) rf.setCenter(n.position.x + 86, n.position.y + 60, { zoom: 1.1, duration: 300 });
                  }}
                >
                  <span className="mono where">{e.line ? `${e.line}:${e.col}` : '—'}</span>
                  <span className="mono ptr">{e.pointer || '/'}</span>
                  {e.node && <span className="mono node">{e.node}</span>}
                  <span>{e.message}</span>
                </div>
              ))}
            </div>
          )}
        </footer>
        {saveAs !== null && (
          <div className="mxr-modal" onClick={() => setSaveAs(null)}>
            <form
              className="mxr-dialog"
              onClick={(e) => e.stopPropagation()}
              onSubmit={(e) => {
                e.preventDefault();
                save(saveAs);
              }}
            >
              <div className="mxr-section-title">Save as a new file in {boot.session.folder}</div>
              <input className="mxr-input" autoFocus value={saveAs} onChange={(e) => setSaveAs(e.target.value)} data-save-as />
              <div className="mxr-dialog-buttons">
                <button type="button" className="mxr-button" onClick={() => setSaveAs(null)}>
                  Cancel
                </button>
                <button type="submit" className="mxr-button primary">
                  Save
                </button>
              </div>
            </form>
          </div>
        )}
      </div>
    </EditorContext.Provider>
  );
}
