// An edge: coloured by the type that flows, its queue (capacity, policy) and, while the
// graph runs, how full that queue is.
import { memo } from 'react';
import { BaseEdge, EdgeLabelRenderer, getBezierPath } from '@xyflow/react';
import { typeColour } from './colours.js';

export const QueueEdge = memo(function QueueEdge(props) {
  const { id, sourceX, sourceY, targetX, targetY, sourcePosition, targetPosition, data, selected } = props;
  const [path, labelX, labelY] = getBezierPath({ sourceX, sourceY, targetX, targetY, sourcePosition, targetPosition });
  const colour = data.problems.length ? '#ff5d5d' : typeColour(data.type);
  const queue = data.queue || {};
  const policy = queue.policy && queue.policy !== 'block' ? queue.policy : '';
  const stats = data.stats;
  const capacity = stats ? stats.capacity : queue.capacity || (queue.policy === 'latest' ? 1 : 4);
  const fill = stats ? Math.min(1, stats.fill / Math.max(1, capacity)) : 0;
  return (
    <>
      <BaseEdge
        id={id}
        path={path}
        style={{
          stroke: colour,
          strokeWidth: selected ? 3 : 2,
          strokeDasharray: data.problems.length ? '6 4' : policy === 'latest' ? '2 4' : undefined,
          opacity: selected ? 1 : 0.85,
        }}
        interactionWidth={16}
      />
      {(stats || policy || data.problems.length > 0) && (
        <EdgeLabelRenderer>
          <div
            className={`mxr-edge-label${data.problems.length ? ' bad' : ''}`}
            style={{ transform: `translate(-50%, -50%) translate(${labelX}px, ${labelY}px)` }}
            title={data.problems.map((p) => p.message).join('\n') || `${data.type}: queue ${capacity}${policy ? ' ' + policy : ''}`}
            data-edge={id}
          >
            {policy && <span className="policy">{policy}</span>}
            {stats && (
              <span className="queue" title={`queue ${stats.fill}/${capacity}, high water ${stats.high_water}`}>
                <span className="bar">
                  <span style={{ width: `${Math.round(fill * 100)}%`, background: fill > 0.75 ? '#ff8a5c' : colour }} />
                </span>
                {stats.fill}/{capacity}
              </span>
            )}
            {data.problems.length > 0 && !stats && <span>!</span>}
          </div>
        </EdgeLabelRenderer>
      )}
    </>
  );
});
