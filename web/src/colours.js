// Colours: one per port type family (so an edge shows what flows), one per partition.

const TYPE_COLOURS = {
  image: '#5aa9ff',
  'image.bgr8': '#5aa9ff',
  'image.gray8': '#9fb4c8',
  mask: '#e8e8e8',
  disparity: '#ffb347',
  depth: '#ff8a5c',
  points3d: '#ff7096',
  'stereo.bgr8': '#7fc8ff',
  rig: '#b794ff',
  camera: '#b794ff',
  blobs2d: '#5fe3a1',
  spheres3d: '#3fd6d0',
  markers: '#ff6fb5',
  events: '#ffd84f',
  scalar: '#b0b7c3',
  int: '#b0b7c3',
  any: '#8a93a3',
};

function hashColour(name) {
  let h = 0;
  for (const c of name) h = (h * 31 + c.charCodeAt(0)) >>> 0;
  return `hsl(${h % 360} 70% 68%)`;
}

export function typeColour(type) {
  if (!type) return '#8a93a3';
  return TYPE_COLOURS[type] || TYPE_COLOURS[type.split('.')[0]] || hashColour(type);
}

const PARTITION_COLOURS = ['#4f8cff', '#f0a030', '#3fbf7f', '#c264ff', '#ff5f6d', '#2ec4d6', '#d6c22e'];

// Map partition name -> colour, in the order the file declares them; `default` (the pool
// of nodes without a partition) last.
export function partitionColours(doc) {
  const names = doc.partitions && typeof doc.partitions === 'object' ? Object.keys(doc.partitions) : [];
  const out = new Map();
  names.forEach((n, i) => out.set(n, PARTITION_COLOURS[i % PARTITION_COLOURS.length]));
  if (!out.has('default')) out.set('default', '#7b8494');
  return out;
}
