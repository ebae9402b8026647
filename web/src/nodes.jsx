// The canvas's node components: a graph node (typed ports, its errors, its live stats),
// a comment, and the coloured box of a partition or a `ui` group.
import { memo, useContext, useState } from 'react';
import { Handle, Position, useConnection } from '@xyflow/react';
import { typeColour } from './colours.js';
import { EditorContext } from './context.js';

function fmt(x, digits = 1) {
  return x == null || Number.isNaN(x) ? '–' : Number(x).toFixed(digits);
}

// While an edge is dragged from an output, inputs it may reach light up, others dim.
function useDragVerdict(nodeId) {
  const conn = useConnection();
  const { canConnect } = useContext(EditorContext);
  if (!conn.inProgress || !conn.fromHandle) return null;
  const from = conn.fromHandle;
  return (port, side) => {
    if (from.type === side) return 'mxr-port-idle';  // same side: not a target
    const [out, inp] = from.type === 'source'
      ? [{ node: from.nodeId, port: from.id }, { node: nodeId, port }]
      : [{ node: nodeId, port }, { node: from.nodeId, port: from.id }];
    return canConnect(out, inp) ? 'mxr-port-ok' : 'mxr-port-bad';
  };
}

export const GraphNode = memo(function GraphNode({ id, data, selected }) {
  const { node, spec, colour, problems, stats, types, preview } = data;
  const { selectPreview } = useContext(EditorContext);
  const verdict = useDragVerdict(id);
  const unknown = !spec || !!spec.error;  // an unknown type, or a graph file that makes no node
  const inputs = spec ? spec.inputs : [];
  const outputs = spec ? spec.outputs : [];
  const rows = Math.max(inputs.length, outputs.length);
  return (
    <div
      className={`mxr-node${selected ? ' selected' : ''}${problems.length ? ' has-problems' : ''}${unknown ? ' unknown' : ''}`}
      style={{ '--part': colour }}
      data-node={node.id}
      title={spec ? spec.error || spec.doc : `unknown node type ${node.type}`}
    >
      <div className="mxr-node-head">
        <span className="mxr-node-id">{node.id}</span>
        <span className="mxr-node-type">{node.type}</span>
        {problems.length > 0 && (
          <span className="mxr-node-badge" title={problems.map((p) => p.message).join('\n')}>
            {problems.length}
          </span>
        )}
      </div>
      <div className="mxr-node-ports" style={{ gridTemplateRows: `repeat(${rows}, 20px)` }}>
        {inputs.map((p, i) => {
          const t = types.inputType(node.id, p.name) || p.type;
          return (
            <div key={`in-${p.name}`} className="mxr-port in" style={{ gridRow: i + 1 }} title={`${p.name}: ${t}${p.required ? '' : ' (optional)'}${p.sync === 'latest' ? ' (latest)' : ''}\n${p.doc}`}>
              <Handle
                type="target"
                position={Position.Left}
                id={p.name}
                className={`${verdict ? verdict(p.name, 'target') : ''}${p.required ? '' : ' optional'}`}
                style={{ '--port': typeColour(t) }}
              />
              <span className="mxr-port-name">{p.name}</span>
            </div>
          );
        })}
        {outputs.map((p, i) => {
          const t = types.outputType(node.id, p.name) || p.type;
          const previewing = preview && preview.port === p.name;
          return (
            <div
              key={`out-${p.name}`}
              className={`mxr-port out${previewing ? ' previewing' : ''}`}
              style={{ gridRow: i + 1 }}
              title={`${p.name}: ${t}\n${p.doc}\nclick to preview`}
              onClick={(e) => {
                e.stopPropagation();
                selectPreview(node.id, p.name);
              }}
            >
              <span className="mxr-port-name">{p.name}</span>
              <Handle type="source" position={Position.Right} id={p.name} className={verdict ? verdict(p.name, 'source') : ''} style={{ '--port': typeColour(t) }} />
            </div>
          );
        })}
      </div>
      {stats && (
        <div
          className="mxr-node-stats"
          data-stats={node.id}
          title={stats.inner ? `its ${stats.inner} inner nodes: the slowest one's fps, p99 summed, drops summed, the fewest fired` : undefined}
        >
          <span className="fps">{fmt(stats.fps)} fps</span>
          <span>p99 {fmt(stats.p99_ms, 2)} ms</span>
          <span className={stats.dropped ? 'warn' : ''}>{stats.dropped} drop</span>
          <span className="fired">{stats.fired}</span>
        </div>
      )}
      {problems.length > 0 && <div className="mxr-node-problem">{problems[0].message}</div>}
    </div>
  );
});

export const CommentNode = memo(function CommentNode({ data, selected }) {
  const { setComment } = useContext(EditorContext);
  const [editing, setEditing] = useState(false);
  const [text, setText] = useState(data.text);
  if (editing)
    return (
      <textarea
        className="mxr-comment editing nodrag"
        autoFocus
        value={text}
        onChange={(e) => setText(e.target.value)}
        onBlur={() => {
          setEditing(false);
          if (text !== data.text) setComment(data.index, text);
        }}
        onKeyDown={(e) => {
          if (e.key === 'Escape') {
            setText(data.text);
            setEditing(false);
          }
        }}
      />
    );
  return (
    <div
      className={`mxr-comment${selected ? ' selected' : ''}`}
      onDoubleClick={() => {
        setText(data.text);
        setEditing(true);
      }}
      title="double-click to edit"
    >
      {data.text || <em>empty comment</em>}
    </div>
  );
});

export const HullNode = memo(function HullNode({ data }) {
  return (
    <div className={`mxr-hull ${data.kind}`} style={{ '--hull': data.colour, width: data.width, height: data.height }}>
      <span className="mxr-hull-label">{data.label}</span>
    </div>
  );
});
