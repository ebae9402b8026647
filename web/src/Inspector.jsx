// The side panel for what is selected: a node's id, partition and params (widgets from
// its spec, defaults greyed, the loader's errors under the field they point to), an
// edge's queue, or the graph itself.
import { useContext, useEffect, useState } from 'react';
import { typeColour } from './colours.js';
import { EditorContext } from './context.js';
import * as G from './graph.js';

const has = (o, k) => o && Object.prototype.hasOwnProperty.call(o, k);

function Problems({ list }) {
  if (!list || !list.length) return null;
  return (
    <div className="mxr-field-problems">
      {list.map((p, i) => (
        <div key={i} className="mxr-field-problem" data-pointer={p.pointer}>
          {p.message}
        </div>
      ))}
    </div>
  );
}

// A text box that edits on Enter or blur, so that typing never makes a step per key.
function Committed({ value, onCommit, className = '', placeholder, multiline, ...rest }) {
  const [text, setText] = useState(value);
  useEffect(() => setText(value), [value]);
  const commit = () => text !== value && onCommit(text);
  const Tag = multiline ? 'textarea' : 'input';
  return (
    <Tag
      {...rest}
      className={className}
      value={text}
      placeholder={placeholder}
      onChange={(e) => setText(e.target.value)}
      onBlur={commit}
      onKeyDown={(e) => {
        if (e.key === 'Enter' && (!multiline || e.ctrlKey || e.metaKey)) {
          e.preventDefault();
          commit();
        }
        if (e.key === 'Escape') setText(value);
      }}
    />
  );
}

function numberText(v) {
  return v === undefined || v === null ? '' : String(v);
}

function ParamField({ param, given, problems, onChange }) {
  const { files } = useContext(EditorContext);
  const isSet = given !== undefined;
  const value = isSet ? given : param.default;
  const shown = param.default === null && !isSet ? undefined : value;
  const required = param.default === null;
  const range =
    param.min != null || param.max != null ? `${param.min ?? '−∞'} … ${param.max ?? '∞'}` : '';
  const label = (
    <div className="mxr-param-label">
      <span className="name">{param.name}</span>
      <span className="kind">{param.type}{param.unit ? ` · ${param.unit}` : ''}{range ? ` · ${range}` : ''}</span>
      {isSet && !required && (
        <button className="mxr-reset" title={`back to the default (${JSON.stringify(param.default)})`} onClick={() => onChange(undefined)}>
          reset
        </button>
      )}
    </div>
  );
  const cls = `mxr-input${isSet ? '' : ' is-default'}${problems && problems.length ? ' bad' : ''}`;
  let widget;
  switch (param.type) {
    case 'int':
    case 'float': {
      const parse = (t) => {
        if (t.trim() === '') return required ? null : undefined;
        const x = Number(t);
        return Number.isFinite(x) ? x : t;  // a non-number goes to the loader, which says why
      };
      const slider = param.min != null && param.max != null && param.max - param.min <= 4096;
      widget = (
        <div className="mxr-number">
          <Committed
            className={cls}
            value={numberText(shown)}
            inputMode="decimal"
            data-param={param.name}
            placeholder={required ? 'required' : ''}
            onCommit={(t) => {
              const v = parse(t);
              if (v !== null) onChange(v);
            }}
          />
          {slider && (
            <input
              type="range"
              className={isSet ? '' : 'is-default'}
              min={param.min}
              max={param.max}
              step={param.type === 'int' ? 1 : (param.max - param.min) / 200}
              value={typeof value === 'number' ? value : param.min}
              onChange={(e) => onChange(Number(e.target.value))}
            />
          )}
        </div>
      );
      break;
    }
    case 'enum':
      widget = (
        <select className={cls} value={typeof value === 'string' ? value : ''} data-param={param.name} onChange={(e) => onChange(e.target.value)}>
          {(param.enum || []).map((c) => (
            <option key={c} value={c}>
              {c}{c === param.default ? '  (default)' : ''}
            </option>
          ))}
          {typeof value === 'string' && !(param.enum || []).includes(value) && <option value={value}>{value}</option>}
        </select>
      );
      break;
    case 'bool':
      widget = (
        <label className={`mxr-toggle${isSet ? '' : ' is-default'}`}>
          <input type="checkbox" checked={value === true} data-param={param.name} onChange={(e) => onChange(e.target.checked)} />
          <span>{value === true ? 'true' : 'false'}</span>
        </label>
      );
      break;
    case 'string':
    case 'input path':
    case 'output path': {
      // An input path resolves against the graph's folder: its files are offered. An
      // output path is relative to the folder graphrun runs in.
      const input = param.type === 'input path';
      const list = input ? `mxr-files-${param.name}` : undefined;
      widget = (
        <>
          <Committed
            className={cls}
            value={shown === undefined ? '' : String(shown)}
            data-param={param.name}
            placeholder={required ? 'required' : ''}
            spellCheck={false}
            list={list}
            title={input ? "a file in the graph's folder" : param.type === 'output path' ? 'written relative to the folder graphrun runs in' : undefined}
            onCommit={(t) => onChange(t === '' && !required ? undefined : t)}
          />
          {input && (
            <datalist id={list}>
              {files.map((f) => (
                <option key={f} value={f} />
              ))}
            </datalist>
          )}
        </>
      );
      break;
    }
    default: {
      // int[], float[], json: JSON text; a text that does not parse stays here, marked.
      widget = <JsonField cls={cls} value={shown} param={param} onChange={onChange} required={required} />;
    }
  }
  return (
    <div className="mxr-param" data-field={param.name}>
      {label}
      {widget}
      <Problems list={problems} />
      {param.doc && <div className="mxr-param-doc">{param.doc}</div>}
    </div>
  );
}

// Text that JSON could not mean as anything but a string: a json param that names a file
// (a scene) takes it as typed, without quotes.
const bareString = (t) => !/^\s*([[{"\-\d]|(true|false|null)\s*$)/.test(t);

function JsonField({ cls, value, param, onChange, required }) {
  const [error, setError] = useState('');
  const text =
    value === undefined ? ''
    : typeof value === 'string' && value !== '' && bareString(value) ? value
    : JSON.stringify(value, null, value && typeof value === 'object' && JSON.stringify(value).length > 40 ? 1 : 0);
  return (
    <>
      <Committed
        multiline
        rows={Math.min(10, Math.max(1, text.split('\n').length))}
        className={`${cls} mono${error ? ' bad' : ''}`}
        value={text}
        data-param={param.name}
        spellCheck={false}
        placeholder={required ? 'required (JSON)' : 'JSON'}
        onCommit={(t) => {
          if (t.trim() === '') {
            setError('');
            if (!required) onChange(undefined);
            return;
          }
          try {
            onChange(bareString(t) ? t.trim() : JSON.parse(t));
            setError('');
          } catch (e) {
            setError(`not JSON: ${e.message}`);
          }
        }}
      />
      {error && <div className="mxr-field-problem">{error}</div>}
      <div className="mxr-param-hint">JSON, or a text such as a file name · Ctrl+Enter applies</div>
    </>
  );
}

function NodeInspector({ doc, index, catalog, problems, edit, types, select }) {
  const node = doc.nodes[index];
  const spec = catalog.types.get(node.type);
  const fields = problems ? problems.fields : new Map();
  const partitions = doc.partitions && typeof doc.partitions === 'object' ? Object.keys(doc.partitions) : [];
  const unknownParams = node.params && spec ? Object.keys(node.params).filter((k) => !spec.params.some((p) => p.name === k)) : [];
  const [idError, setIdError] = useState('');
  return (
    <div className="mxr-inspector" data-inspect={node.id}>
      <div className="mxr-section-title">Node</div>
      <div className="mxr-param">
        <div className="mxr-param-label"><span className="name">id</span></div>
        <Committed
          className={`mxr-input${idError ? ' bad' : ''}`}
          value={node.id || ''}
          data-param="id"
          spellCheck={false}
          onCommit={(t) => {
            if (!/^[A-Za-z0-9_-]+$/.test(t)) return setIdError('letters, digits, _ and - only');
            if (t !== node.id && G.nodeIndex(doc, t) >= 0) return setIdError(`'${t}' is taken`);
            setIdError('');
            edit((d) => G.renameNode(d, index, t));
            select({ kind: 'node', id: t });  // the selection follows the node, not its old id
          }}
        />
        {idError && <div className="mxr-field-problem">{idError}</div>}
        <Problems list={fields.get('id')} />
      </div>
      <div className="mxr-type-line">
        <span className="mono">{node.type}</span>
      </div>
      {spec && <div className="mxr-type-doc">{spec.doc}</div>}
      <Problems list={[...(fields.get('') || []), ...(fields.get('type') || [])]} />
      <div className="mxr-row2">
        <div className="mxr-param">
          <div className="mxr-param-label"><span className="name">partition</span></div>
          <select
            className={`mxr-input${has(node, 'partition') ? '' : ' is-default'}`}
            value={node.partition || ''}
            onChange={(e) => edit((d) => G.setNodeField(d, index, 'partition', e.target.value || undefined))}
          >
            <option value="">default pool</option>
            {partitions.map((p) => (
              <option key={p} value={p}>{p}</option>
            ))}
          </select>
          <Problems list={fields.get('partition')} />
        </div>
        <div className="mxr-param">
          <div className="mxr-param-label"><span className="name">on_error</span></div>
          <select
            className={`mxr-input${has(node, 'on_error') ? '' : ' is-default'}`}
            value={node.on_error || 'stop'}
            onChange={(e) => edit((d) => G.setNodeField(d, index, 'on_error', e.target.value === 'stop' && !has(node, 'on_error') ? undefined : e.target.value))}
          >
            <option value="stop">stop</option>
            <option value="skip">skip</option>
          </select>
        </div>
      </div>
      {spec && spec.params.length > 0 && <div className="mxr-section-title">Params</div>}
      {spec &&
        spec.params.map((p) => (
          <ParamField
            key={p.name}
            param={p}
            given={has(node.params, p.name) ? node.params[p.name] : undefined}
            problems={fields.get(`params/${p.name}`)}
            onChange={(v) => edit((d) => G.setParam(d, index, p.name, v))}
          />
        ))}
      {unknownParams.map((k) => (
        <div className="mxr-param" key={k} data-field={k}>
          <div className="mxr-param-label">
            <span className="name">{k}</span>
            <button className="mxr-reset" onClick={() => edit((d) => G.setParam(d, index, k, undefined))}>remove</button>
          </div>
          <div className="mxr-input bad mono">{JSON.stringify(node.params[k])}</div>
          <Problems list={fields.get(`params/${k}`)} />
        </div>
      ))}
      <Problems list={fields.get('params')} />
      {spec && (
        <>
          <div className="mxr-section-title">Ports</div>
          <div className="mxr-ports-list">
            {spec.inputs.map((p) => (
              <div key={`i${p.name}`} className="mxr-port-row" title={p.doc}>
                <span className="dot" style={{ background: typeColour(types.inputType(node.id, p.name)) }} />
                <span className="mono">in {p.name}</span>
                <span className="mono dim">{types.inputType(node.id, p.name)}</span>
                <span className="dim">{p.required ? '' : 'optional'}{p.sync === 'latest' ? ' latest' : ''}</span>
              </div>
            ))}
            {spec.outputs.map((p) => (
              <div key={`o${p.name}`} className="mxr-port-row" title={p.doc}>
                <span className="dot" style={{ background: typeColour(types.outputType(node.id, p.name)) }} />
                <span className="mono">out {p.name}</span>
                <span className="mono dim">{types.outputType(node.id, p.name)}</span>
              </div>
            ))}
          </div>
        </>
      )}
      <div className="mxr-param">
        <div className="mxr-param-label"><span className="name">doc</span></div>
        <Committed
          multiline
          rows={2}
          className={`mxr-input${has(node, 'doc') ? '' : ' is-default'}`}
          value={node.doc || ''}
          placeholder="what this node is for"
          onCommit={(t) => edit((d) => G.setNodeField(d, index, 'doc', t || undefined))}
        />
      </div>
    </div>
  );
}

function EdgeInspector({ doc, index, edit, problems, types }) {
  const e = doc.edges[index];
  const q = e.queue || {};
  const a = G.parseEndpoint(e.from);
  const type = a ? types.outputType(a.node, a.port) : null;
  const setQueue = (key, v) =>
    edit((d) => {
      const next = { ...(d.edges[index].queue || {}) };
      if (v === undefined) delete next[key];
      else next[key] = v;
      if (next.policy === 'latest') delete next.capacity;
      return G.setEdgeQueue(d, index, next);
    });
  return (
    <div className="mxr-inspector">
      <div className="mxr-section-title">Edge</div>
      <div className="mxr-edge-ends mono">
        {e.from} <span className="dim">→</span> {e.to}
      </div>
      {type && (
        <div className="mxr-port-row">
          <span className="dot" style={{ background: typeColour(type) }} />
          <span className="mono">{type}</span>
        </div>
      )}
      <Problems list={problems} />
      <div className="mxr-row2">
        <div className="mxr-param">
          <div className="mxr-param-label"><span className="name">policy</span></div>
          <select className={`mxr-input${q.policy ? '' : ' is-default'}`} value={q.policy || 'block'} onChange={(ev) => setQueue('policy', ev.target.value === 'block' && !q.policy ? undefined : ev.target.value)}>
            <option value="block">block (lossless)</option>
            <option value="drop_oldest">drop_oldest</option>
            <option value="latest">latest (mailbox)</option>
          </select>
        </div>
        <div className="mxr-param">
          <div className="mxr-param-label"><span className="name">capacity</span></div>
          <Committed
            className={`mxr-input${q.capacity ? '' : ' is-default'}`}
            value={String(q.capacity ?? (q.policy === 'latest' ? 1 : 4))}
            disabled={q.policy === 'latest'}
            onCommit={(t) => setQueue('capacity', t.trim() === '' ? undefined : Number(t))}
          />
        </div>
      </div>
    </div>
  );
}

function GraphInspector({ doc, edit, problems }) {
  const partitions = doc.partitions && typeof doc.partitions === 'object' ? doc.partitions : {};
  const [newName, setNewName] = useState('');
  const setPartition = (name, value) =>
    edit((d) => {
      const next = { ...(d.partitions || {}) };
      if (value === undefined) delete next[name];
      else next[name] = value;
      return G.setTop(d, 'partitions', next);
    });
  return (
    <div className="mxr-inspector">
      <div className="mxr-section-title">Graph</div>
      <div className="mxr-param">
        <div className="mxr-param-label"><span className="name">name</span></div>
        <Committed className="mxr-input" value={doc.name || ''} onCommit={(t) => edit((d) => G.setTop(d, 'name', t || undefined))} />
      </div>
      <div className="mxr-param">
        <div className="mxr-param-label"><span className="name">doc</span></div>
        <Committed multiline rows={4} className="mxr-input" value={doc.doc || ''} onCommit={(t) => edit((d) => G.setTop(d, 'doc', t || undefined))} />
      </div>
      <Problems list={problems} />
      <div className="mxr-section-title">Partitions</div>
      {Object.entries(partitions).map(([name, p]) => (
        <div className="mxr-partition-row" key={name}>
          <span className="mono">{name}</span>
          <label className="mxr-toggle small">
            <input
              type="checkbox"
              checked={!!p.main_thread}
              onChange={(e) => {
                const next = { ...p };
                if (e.target.checked) {
                  delete next.threads;
                  next.main_thread = true;
                } else delete next.main_thread;
                setPartition(name, next);
              }}
            />
            <span>main thread</span>
          </label>
          {!p.main_thread && (
            <Committed
              className="mxr-input tiny"
              value={String(p.threads ?? '')}
              placeholder="cores"
              title="threads"
              onCommit={(t) => {
                const next = { ...p };
                if (t.trim() === '') delete next.threads;
                else next.threads = Number(t);
                setPartition(name, next);
              }}
            />
          )}
          <button className="mxr-reset" onClick={() => setPartition(name, undefined)}>remove</button>
        </div>
      ))}
      <div className="mxr-partition-row">
        <input className="mxr-input" placeholder="new partition" value={newName} onChange={(e) => setNewName(e.target.value)} />
        <button
          className="mxr-button small"
          disabled={!newName || has(partitions, newName)}
          onClick={() => {
            setPartition(newName, { threads: 1 });
            setNewName('');
          }}
        >
          add
        </button>
      </div>
      <div className="mxr-help">
        Drag a node type from the palette onto the canvas; drag from an output to an input to connect (refused when the types do not
        connect). Click an output's name to preview it while the graph runs. Delete removes the selection; Ctrl+Z / Ctrl+Shift+Z undo
        and redo; Ctrl+S saves.
      </div>
    </div>
  );
}

export function Inspector({ doc, catalog, selection, select, placed, edit, types }) {
  if (selection && selection.kind === 'node') {
    const index = G.nodeIndex(doc, selection.id);
    if (index >= 0) {
      const edgeProblems = [...placed.edges.values()].flat().filter((p) => p.node === selection.id);
      const own = placed.nodes.get(index);
      const merged = own || edgeProblems.length ? { all: [], fields: new Map(own ? own.fields : []) } : null;
      if (merged && edgeProblems.length) merged.fields.set('', [...(merged.fields.get('') || []), ...edgeProblems]);
      return <NodeInspector doc={doc} index={index} catalog={catalog} problems={merged} edit={edit} types={types} select={select} />;
    }
  }
  if (selection && selection.kind === 'edge' && doc.edges && doc.edges[selection.index])
    return <EdgeInspector doc={doc} index={selection.index} edit={edit} problems={placed.edges.get(selection.index)} types={types} />;
  return <GraphInspector doc={doc} edit={edit} problems={placed.global} />;
}
