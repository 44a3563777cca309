// The policy graph: nodes coloured by EC type with the event each waits for, edges labelled by
// the event that takes them (laid out by dagre); during a run the active node is lit. Versions,
// and a diff of two.
import dagre from '@dagrejs/dagre';
import { useEffect, useMemo, useState } from 'preact/hooks';
import {
  diffMark,
  EC_COLORS,
  EC_NAMES,
  layoutInput,
  eventWords,
  nodeLines,
  type Policy,
  type PolicyDiff,
} from '../graph';
import { useStore } from '../hooks';
import type { Job, Store } from '../store';

interface Laid {
  width: number;
  height: number;
  nodes: { id: string; x: number; y: number; width: number; height: number }[];
  edges: { id: string; points: [number, number][]; label?: { text: string; x: number; y: number; width: number } }[];
}

/** The graph laid out by dagre: boxes by their top-left corner, edges as polylines. */
export function layout(p: Policy): Laid {
  const { graph } = layoutInput(p);
  const g = new dagre.graphlib.Graph({ multigraph: true });
  g.setGraph({ ...graph.options });
  g.setDefaultEdgeLabel(() => ({}));
  for (const n of graph.nodes) g.setNode(n.id, { width: n.width, height: n.height });
  for (const e of graph.edges)
    g.setEdge(e.from, e.to, { width: e.labelWidth, height: e.labelHeight, labelpos: 'r', labeloffset: 6 }, e.id);
  dagre.layout(g);
  const info = g.graph() as { width?: number; height?: number };
  return {
    width: info.width ?? 0,
    height: info.height ?? 0,
    nodes: graph.nodes.map((n) => {
      const d = g.node(n.id) as { x: number; y: number };
      return { id: n.id, x: d.x - n.width / 2, y: d.y - n.height / 2, width: n.width, height: n.height };
    }),
    edges: graph.edges.map((e) => {
      const d = g.edge({ v: e.from, w: e.to, name: e.id }) as { points?: { x: number; y: number }[]; x?: number; y?: number };
      return {
        id: e.id,
        points: (d.points ?? []).map((q) => [q.x, q.y] as [number, number]),
        label: { text: e.label, x: (d.x ?? 0) - e.labelWidth / 2, y: (d.y ?? 0) + e.labelHeight / 2, width: e.labelWidth },
      };
    }),
  };
}

/** The policy a running execution runs and the node it is in. */
function running(store: Store): { policyId: number; node: string | null } | null {
  const j = Object.values(store.s.jobs)
    .filter((x: Job) => x.kind === 'execution' && (x.state === 'running' || x.state === 'finishing'))
    .at(-1);
  if (!j) return null;
  const started = j.log?.filter((e) => e.type === 'node_started').at(-1);
  const pid = Number(store.s.follow[`policy-of-${j.id}`] ?? NaN);
  return { policyId: pid, node: started ? String(started.node) : null };
}

export function PolicyGraph({ policy, active, diff, onPick, picked }: { policy: Policy; active: string | null; diff: PolicyDiff | null; onPick?: (id: string) => void; picked?: string | null }) {
  const laid = useMemo(() => {
    try {
      return { ok: layout(policy) };
    } catch (e) {
      return { err: String(e) };
    }
  }, [policy]);
  if ('err' in laid) return <p class="refusal">The graph could not be laid out: {laid.err}</p>;
  return <GraphSvg laid={laid.ok!} policy={policy} active={active} diff={diff} onPick={onPick} picked={picked} />;
}

function GraphSvg({ laid, policy, active, diff, onPick, picked }: { laid: Laid; policy: Policy; active: string | null; diff: PolicyDiff | null; onPick?: (id: string) => void; picked?: string | null }) {
  const pad = 16;
  const byId = new Map(policy.nodes.map((n) => [n.id, n]));
  return (
    <svg
      class="graph"
      viewBox={`${-pad} ${-pad} ${laid.width + 2 * pad} ${laid.height + 2 * pad}`}
      width={laid.width + 2 * pad}
      height={laid.height + 2 * pad}
      role={onPick ? 'group' : 'img'}
      aria-label={`Policy graph: ${policy.nodes.length} nodes, ${policy.edges.length} transitions${active ? `; running ${active}` : ''}`}
    >
      <defs>
        <marker id="arrow" viewBox="0 0 10 10" refX="9" refY="5" markerWidth="7" markerHeight="7" orient="auto-start-reverse">
          <path d="M 0 0 L 10 5 L 0 10 z" fill="#555" />
        </marker>
      </defs>
      {laid.edges.map((e) => {
        const mark = diffMark(diff, e.id, true);
        return (
          <g key={e.id} class={`edge ${mark ?? ''}`}>
            <polyline points={e.points.map((p) => p.join(',')).join(' ')} fill="none" stroke={mark ? '#0a7d32' : '#555'} stroke-width={mark ? 2.5 : 1.5} marker-end="url(#arrow)" />
            {e.label && (
              <text x={e.label.x + 2} y={e.label.y - 3} class="edge-label">
                {e.label.text}
              </text>
            )}
          </g>
        );
      })}
      {laid.nodes.map((n) => {
        const node = byId.get(n.id)!;
        const [a, b] = nodeLines(node);
        const mark = diffMark(diff, n.id);
        const isActive = n.id === active;
        return (
          <g
            key={n.id}
            class={`node ${isActive ? 'active' : ''} ${mark ?? ''}`}
            data-node={n.id}
            data-active={isActive ? 'true' : undefined}
            transform={`translate(${n.x},${n.y})`}
            onClick={() => onPick?.(n.id)}
            tabindex={onPick ? 0 : undefined}
            role={onPick ? 'button' : undefined}
            aria-current={isActive ? 'step' : undefined}
            onKeyDown={(e) => {
              if (onPick && e.key === 'Enter') onPick(n.id);
            }}
          >
            {isActive && <rect x={-5} y={-5} width={n.width + 10} height={n.height + 10} rx={10} class="glow" />}
            <rect width={n.width} height={n.height} rx={7} fill={EC_COLORS[node.kind] ?? '#777'} stroke={n.id === picked ? '#111' : mark === 'added' ? '#0a7d32' : mark === 'changed' ? '#e0a000' : 'none'} stroke-width={3} stroke-dasharray={mark === 'changed' && n.id !== picked ? '6 3' : undefined} />
            <text x={n.width / 2} y={16} text-anchor="middle" class="node-title">
              {a}
            </text>
            <text x={n.width / 2} y={32} text-anchor="middle" class="node-sub">
              {b}
            </text>
          </g>
        );
      })}
    </svg>
  );
}

export function PolicyView({ store }: { store: Store }) {
  useStore(store);
  const versions = store.s.policies;
  const [pick, setPick] = useState<number | null>(null);
  const [against, setAgainst] = useState<number | null>(null);
  const [diff, setDiff] = useState<PolicyDiff | null>(null);
  const [node, setNode] = useState<string | null>(null);
  const id = pick ?? versions.at(-1)?.id ?? null;
  const policy = id !== null ? store.s.policyGraphs[id] : null;
  useEffect(() => {
    if (id !== null) void store.policyGraph(id);
  }, [id]);
  // A correction just made a version: show it against the one the run used.
  const asked = store.s.diffAsked;
  useEffect(() => {
    if (!asked) return;
    setPick(asked.to);
    setAgainst(asked.from);
    store.set({ diffAsked: null });
  }, [asked]);
  useEffect(() => {
    setDiff(null);
    if (id === null || against === null || against === id) return;
    void store.act(`compare version ${id} with ${against}`, async () =>
      setDiff(await store.api.get<PolicyDiff>(`/api/v1/policies/${against}/diff/${id}`)),
    );
  }, [id, against]);
  const run = running(store);
  // Lit only on the version that runs (a run started elsewhere names its version when it ends).
  const active = run && run.policyId === id ? run.node : null;
  const fallbackActive = active;
  const n = policy?.nodes.find((x) => x.id === node);
  const row = versions.find((v) => v.id === id);
  return (
    <div class="view policy-view">
      <h2 class="view-title">Policy</h2>
      {versions.length === 0 ? (
        <p>No policy yet: approve a segmentation and augment it.</p>
      ) : (
        <>
          <div class="row">
            <label>
              Version
              <select value={id ?? ''} onChange={(e) => setPick(Number((e.target as HTMLSelectElement).value))}>
                {versions.map((v) => (
                  <option key={v.id} value={v.id}>
                    {v.name} v{v.version} (id {v.id}) · {v.reason.length > 60 ? `${v.reason.slice(0, 59)}…` : v.reason}
                  </option>
                ))}
              </select>
            </label>
            <label>
              Compare with
              <select value={against ?? ''} onChange={(e) => { const v = (e.target as HTMLSelectElement).value; setAgainst(v ? Number(v) : null); }}>
                <option value="">— none —</option>
                {versions
                  .filter((v) => v.id !== id)
                  .map((v) => (
                    <option key={v.id} value={v.id}>
                      {v.name} v{v.version} (id {v.id})
                    </option>
                  ))}
              </select>
            </label>
            {id !== null && (
              <a class="button" href={`/api/v1/policies/${id}/export`} download>
                Export JSON
              </a>
            )}
          </div>
          {row && (
            <p class="muted">
              {row.reason} · by {row.author} · {new Date(row.created_at).toLocaleString()}
              {row.parent_id ? ` · from id ${row.parent_id}` : ''}
            </p>
          )}
          <div class="legend" aria-label="EC types">
            {Object.entries(EC_COLORS).map(([k, c]) => (
              <span key={k}>
                <i style={{ background: c }} /> {EC_NAMES[k]}
              </span>
            ))}
            {fallbackActive && <span class="pill ok">running: {fallbackActive}</span>}
          </div>
          <div class="policy-cols">
          <div class="graph-wrap" tabIndex={0} aria-label="The policy graph (scrolls)">{policy ? <PolicyGraph policy={policy} active={fallbackActive} diff={diff} onPick={setNode} picked={node} /> : <p class="muted">loading…</p>}</div>
          <div>
          {diff && (
            <section class="panel" aria-labelledby="diff-h">
              <h3 id="diff-h">
                What changed from id {against} to id {id} (added: green outline, changed: dashed amber)
              </h3>
              <ul>
                <li>nodes added: {diff.nodes_added.join(', ') || 'none'}</li>
                <li>nodes removed: {diff.nodes_removed.join(', ') || 'none'}</li>
                <li>
                  nodes changed:{' '}
                  {Object.entries(diff.nodes_changed)
                    .map(([k, v]) => `${k} (${(v as string[]).join(', ')})`)
                    .join('; ') || 'none'}
                </li>
                <li>edges added: {diff.edges_added.join(', ') || 'none'}</li>
                <li>edges removed: {diff.edges_removed.join(', ') || 'none'}</li>
              </ul>
            </section>
          )}
          {n && (
            <section class="panel" aria-labelledby="node-h">
              <h3 id="node-h">
                {n.id} · {EC_NAMES[n.kind] ?? n.kind} · until {eventWords(n.expected_event)}
              </h3>
              <p>{paramsWords(n.params ?? {})}</p>
              {n.source_segment && (
                <p class="muted">
                  from segment {n.source_segment.index + 1} ({n.source_segment.start_secs.toFixed(2)}–{n.source_segment.end_secs.toFixed(2)} s)
                </p>
              )}
              <ul>
                {(n.evidence ?? []).map((e, i) => (
                  <li key={i}>
                    {e.action}: {e.blocked ? 'blocked' : 'free'} — {e.decision}
                  </li>
                ))}
              </ul>
            </section>
          )}
          {!n && <p class="muted">Select a node (click, or Tab to it and press Enter) for what augmentation found there.</p>}
          </div>
          </div>
        </>
      )}
    </div>
  );
}

const v3 = (a: unknown) => (Array.isArray(a) ? `[${a.map((x) => Number(x).toFixed(2)).join(' ')}]` : '?');

/** A node's model in words: what the primitive will do. */
export function paramsWords(p: Record<string, any>): string {
  switch (p.model) {
    case 'free_space':
      return `Moves through ${(p.trajectory ?? []).length} demonstrated waypoints${p.visual_reference ? ', aligned by the wrist camera' : ''}.`;
    case 'plane':
      return `Slides on a plane with normal ${v3(p.normal)}, then searches in a spiral${p.visual_reference ? ' after a visual servo' : ''}.`;
    case 'translation':
      return `Slides along ${v3(p.direction)}, its direction tracked as it goes.`;
    case 'rotation':
      return `Turns ${((Number(p.angle_rad) * 180) / Math.PI).toFixed(0)}° about ${v3(p.axis)}${p.about_tool_axis ? ' (the tool’s own axis)' : ''}, the axis tracked as it goes.`;
    default:
      return '';
  }
}
