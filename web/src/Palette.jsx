// The node types by area, with their docs; search by name or doc. Drag one onto the
// canvas, or double-click it to add it in the middle of the view.
import { useMemo, useState } from 'react';
import { area, shortName } from './graph.js';
import { typeColour } from './colours.js';

export function Palette({ catalog, onAdd }) {
  const [query, setQuery] = useState('');
  const [open, setOpen] = useState(() => new Set());
  const [hover, setHover] = useState(null);
  const groups = useMemo(() => {
    const q = query.trim().toLowerCase();
    const out = new Map();
    for (const t of catalog.types.values()) {
      if (q && !t.type.toLowerCase().includes(q) && !t.doc.toLowerCase().includes(q)) continue;
      const a = area(t.type);
      if (!out.has(a)) out.set(a, []);
      out.get(a).push(t);
    }
    return [...out.entries()].sort((x, y) => x[0].localeCompare(y[0]));
  }, [catalog, query]);
  const searching = query.trim() !== '';
  const shown = hover && catalog.types.get(hover);
  return (
    <aside className="mxr-palette">
      <input className="mxr-search" placeholder="Search nodes…" value={query} onChange={(e) => setQuery(e.target.value)} data-search />
      <div className="mxr-palette-list">
        {groups.map(([a, types]) => {
          const expanded = searching || open.has(a);
          return (
            <div key={a} className="mxr-area">
              <button
                className="mxr-area-head"
                onClick={() => {
                  const next = new Set(open);
                  if (next.has(a)) next.delete(a);
                  else next.add(a);
                  setOpen(next);
                }}
              >
                <span className={`chev${expanded ? ' open' : ''}`}>▸</span>
                {a}
                <span className="count">{types.length}</span>
              </button>
              {expanded &&
                types.map((t) => (
                  <div
                    key={t.type}
                    className={`mxr-palette-item${t.error ? ' broken' : ''}`}
                    draggable
                    data-type={t.type}
                    onDragStart={(e) => {
                      e.dataTransfer.setData('application/x-mxr-type', t.type);
                      e.dataTransfer.effectAllowed = 'copy';
                    }}
                    onDoubleClick={() => onAdd(t.type)}
                    onMouseEnter={() => setHover(t.type)}
                    onMouseLeave={() => setHover(null)}
                  >
                    <div className="name">{shortName(t.type)}</div>
                    <div className="doc">{t.error || t.doc}</div>
                  </div>
                ))}
            </div>
          );
        })}
        {groups.length === 0 && <div className="mxr-empty">no node type matches “{query}”</div>}
      </div>
      {shown && (
        <div className="mxr-palette-doc">
          <div className="mono">{shown.type}</div>
          <div>{shown.doc}</div>
          {shown.error && <div className="mxr-field-problem">{shown.error}</div>}
          <div className="mxr-palette-ports">
            {shown.inputs.map((p) => (
              <span key={`i${p.name}`} className="chip" style={{ '--chip': typeColour(p.type) }}>
                ◂ {p.name}: {p.type}
              </span>
            ))}
            {shown.outputs.map((p) => (
              <span key={`o${p.name}`} className="chip" style={{ '--chip': typeColour(p.type) }}>
                {p.name}: {p.type} ▸
              </span>
            ))}
          </div>
        </div>
      )}
    </aside>
  );
}
