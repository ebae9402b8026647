// The newest packet on one output while the graph runs: a JPEG for images, masks and
// disparity (colourised), JSON for the rest. A new one is asked for only when the last
// has arrived, at most four times a second.
import { useEffect, useRef, useState } from 'react';
import { previewJson, previewUrl } from './api.js';

const PERIOD_MS = 250;
const IMAGE_TYPES = /^(image|mask|disparity|depth|points3d)/;

export function Preview({ target, type, running, runId, onClose }) {
  const [n, setN] = useState(0);
  const [json, setJson] = useState(null);
  const [note, setNote] = useState('');
  const [frames, setFrames] = useState(0);
  const busy = useRef(false);
  const isImage = type && IMAGE_TYPES.test(type);

  useEffect(() => {
    setFrames(0);
    setJson(null);
    setNote('');
  }, [target && target.node, target && target.port, runId]);

  useEffect(() => {
    if (!target || !running) return undefined;
    const timer = setInterval(() => {
      if (busy.current) return;
      busy.current = true;
      setN((x) => x + 1);
      if (!isImage) {
        previewJson(target.node, target.port, Date.now())
          .then((r) => {
            if (r) {
              setJson(r);
              setFrames((f) => f + 1);
            }
          })
          .catch((e) => setNote(e.message))
          .finally(() => (busy.current = false));
      }
    }, PERIOD_MS);
    return () => clearInterval(timer);
  }, [target, running, isImage]);

  if (!target) return null;
  return (
    <div className="mxr-preview" data-preview={`${target.node}.${target.port}`}>
      <div className="mxr-preview-head">
        <span className="mono">
          {target.node}.{target.port}
        </span>
        <span className="dim mono">{type}</span>
        <span className="grow" />
        <span className="dim" data-preview-frames={frames}>{frames ? `${frames} updates` : ''}</span>
        <button className="mxr-icon" title="close the preview" onClick={onClose}>
          ×
        </button>
      </div>
      <div className="mxr-preview-body">
        {!running && frames === 0 && <div className="mxr-empty">Run the graph to see what flows out of this port.</div>}
        {isImage && (running || frames > 0) && n > 0 && (
          <img
            alt={`${target.node}.${target.port}`}
            src={previewUrl(target.node, target.port, `${runId}-${n}`)}
            onLoad={() => {
              busy.current = false;
              setFrames((f) => f + 1);
              setNote('');
            }}
            onError={() => {
              busy.current = false;
              setNote('no packet yet');
            }}
          />
        )}
        {!isImage && json && <pre className="mono">{pretty(json.text)}</pre>}
        {note && <div className="mxr-empty">{note}</div>}
      </div>
    </div>
  );
}

function pretty(text) {
  try {
    return JSON.stringify(JSON.parse(text), null, 1);
  } catch {
    return text;
  }
}
