// Auto-layout with elkjs (layered, left to right, ports on the sides), for graphs whose
// nodes carry no ui.pos and for the Layout button.
import ELK from 'elkjs/lib/elk.bundled.js';
import { parseEndpoint } from './graph.js';

const elk = new ELK();

export const NODE_WIDTH = 172;
export function nodeHeight(spec) {
  return 52 + 20 * Math.max(spec ? spec.inputs.length : 1, spec ? spec.outputs.length : 1, 1);
}

// Map node id -> [x, y].
export async function layout(doc, catalog, sizes = new Map()) {
  const nodes = (doc.nodes || []).filter((n) => n && typeof n.id === 'string');
  const ids = new Set(nodes.map((n) => n.id));
  const graph = {
    id: 'root',
    layoutOptions: {
      'elk.algorithm': 'layered',
      'elk.direction': 'RIGHT',
      'elk.layered.spacing.nodeNodeBetweenLayers': '90',
      'elk.spacing.nodeNode': '40',
      'elk.layered.nodePlacement.strategy': 'BRANDES_KOEPF',
      'elk.layered.crossingMinimization.semiInteractive': 'true',
      'elk.portConstraints': 'FIXED_ORDER',
    },
    children: nodes.map((n) => {
      const spec = catalog.types.get(n.type);
      const size = sizes.get(n.id);
      return {
        id: n.id,
        width: size ? size.width : NODE_WIDTH,
        height: size ? size.height : nodeHeight(spec),
        ports: [
          ...(spec ? spec.inputs : []).map((p, i) => ({ id: `${n.id}.in.${p.name}`, layoutOptions: { 'elk.port.side': 'WEST', 'elk.port.index': String(i) } })),
          ...(spec ? spec.outputs : []).map((p, i) => ({ id: `${n.id}.out.${p.name}`, layoutOptions: { 'elk.port.side': 'EAST', 'elk.port.index': String(i) } })),
        ],
      };
    }),
    edges: (doc.edges || []).flatMap((e, i) => {
      const a = parseEndpoint(e && e.from), b = parseEndpoint(e && e.to);
      if (!a || !b || !ids.has(a.node) || !ids.has(b.node)) return [];
      const na = nodes.find((n) => n.id === a.node), nb = nodes.find((n) => n.id === b.node);
      const sa = catalog.types.get(na.type), sb = catalog.types.get(nb.type);
      const pa = sa && sa.outputs.some((p) => p.name === a.port) ? `${a.node}.out.${a.port}` : a.node;
      const pb = sb && sb.inputs.some((p) => p.name === b.port) ? `${b.node}.in.${b.port}` : b.node;
      return [{ id: `e${i}`, sources: [pa], targets: [pb] }];
    }),
  };
  const out = await elk.layout(graph);
  return new Map(out.children.map((c) => [c.id, [Math.round(c.x + 40), Math.round(c.y + 40)]]));
}
