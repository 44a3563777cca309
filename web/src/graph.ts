// The policy graph as the layout library (dagre) lays it out: nodes coloured by EC type with their expected
// event, edges labelled by the event that takes them, the active node lit, a diff marked.

export type EcKind = 'free_space' | 'plane' | 'translation' | 'rotation';

export interface PolicyNode {
  id: string;
  kind: string;
  expected_event?: string;
  source_segment?: { index: number; start_secs: number; end_secs: number } | null;
  params?: Record<string, unknown>;
  evidence?: { action: string; decision: string; blocked: boolean }[];
}

export interface PolicyEdge {
  from: string;
  to: string;
  on: string;
}

export interface Policy {
  version?: number;
  task?: string;
  start: string;
  nodes: PolicyNode[];
  edges: PolicyEdge[];
}

/** The EC type's colour (the same in the graph, the segment bar and the legend). */
export const EC_COLORS: Record<string, string> = {
  free_space: '#2a63a3',
  plane: '#21704a',
  translation: '#9a4d05',
  rotation: '#7a34a3',
};

export const EC_NAMES: Record<string, string> = {
  free_space: 'free space',
  plane: 'plane',
  translation: 'translation',
  rotation: 'rotation',
  in_contact: 'in contact',
};

/** An event in plain words. */
export function eventWords(e: string | undefined | null): string {
  switch ((e ?? '').replace(/([a-z])([A-Z])/g, '$1_$2').toLowerCase()) {
    case 'making_contact':
      return 'a new contact';
    case 'breaking_contact':
      return 'the contact breaks';
    case 'gripper_close':
      return 'the gripper closes';
    case 'gripper_open':
      return 'the gripper opens';
    case 'done':
      return 'the end';
    case 'timeout':
      return 'nothing within the time allowed';
    default:
      return e ? e.replace(/_/g, ' ') : '—';
  }
}

export interface LayoutNode {
  id: string;
  width: number;
  height: number;
  lines: [string, string];
}
export interface LayoutEdge {
  id: string;
  from: string;
  to: string;
  label: string;
  labelWidth: number;
  labelHeight: number;
}
export interface LayoutInput {
  options: { rankdir: 'TB' | 'LR'; nodesep: number; ranksep: number; edgesep: number; marginx: number; marginy: number };
  nodes: LayoutNode[];
  edges: LayoutEdge[];
}

/** Text width estimate for layout, px (the app's font at 12 px is about 7 px a character). */
export const textWidth = (s: string, px = 12): number => Math.ceil(s.length * px * 0.58) + 8;

/** Each node's two lines: its id and kind, and what it waits for. */
export function nodeLines(n: PolicyNode): [string, string] {
  return [`${n.id} · ${EC_NAMES[n.kind] ?? n.kind}`, `until ${eventWords(n.expected_event)}`];
}

/** An edge's key, as the server's policy diff writes it: `from -event-> to`. */
export const edgeId = (e: PolicyEdge): string => `${e.from} -${e.on}-> ${e.to}`;

/**
 * The layout input for the graph-layout library (dagre, layered): top to bottom (a policy reads
 * as a list of steps, and seven fit the height of a laptop screen), one node per
 * policy node sized to its text, one edge per transition labelled by its event (the label
 * sized so the layout keeps room for it). Edges to unknown nodes are left out, and reported,
 * rather than failing the layout.
 */
export function layoutInput(p: Policy): { graph: LayoutInput; dangling: string[] } {
  const ids = new Set(p.nodes.map((n) => n.id));
  const nodes = p.nodes.map((n) => {
    const lines = nodeLines(n);
    return {
      id: n.id,
      width: Math.max(textWidth(lines[0]), textWidth(lines[1]), 96),
      height: 40,
      lines,
    };
  });
  const dangling: string[] = [];
  const edges: LayoutEdge[] = [];
  for (const e of p.edges) {
    if (!ids.has(e.from) || !ids.has(e.to)) {
      dangling.push(edgeId(e));
      continue;
    }
    const label = eventWords(e.on);
    edges.push({ id: edgeId(e), from: e.from, to: e.to, label, labelWidth: textWidth(label, 11), labelHeight: 14 });
  }
  return {
    graph: {
      options: { rankdir: 'TB', nodesep: 36, ranksep: 12, edgesep: 14, marginx: 8, marginy: 8 },
      nodes,
      edges,
    },
    dangling,
  };
}

export interface PolicyDiff {
  nodes_added: string[];
  nodes_removed: string[];
  nodes_changed: Record<string, unknown>;
  edges_added: string[];
  edges_removed: string[];
}

/** How a node or edge reads in a diff against an older version: added, changed, or as it was. */
export function diffMark(diff: PolicyDiff | null, id: string, isEdge = false): 'added' | 'changed' | null {
  if (!diff) return null;
  if (isEdge) return diff.edges_added.includes(id) ? 'added' : null;
  if (diff.nodes_added.includes(id)) return 'added';
  if (id in diff.nodes_changed) return 'changed';
  return null;
}

/** The node a run is in from its job's progress: the first not yet ended. */
export function activeNode(p: Policy | null, done: number, running: boolean): string | null {
  if (!p || !running) return null;
  return p.nodes[Math.min(done, p.nodes.length - 1)]?.id ?? null;
}
