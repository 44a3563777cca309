// Running a policy version on the live cell: variant, seed, the board moved or not; a live
// force plot per axis with F_m and the tolerance drawn; the graph with the active node; the
// event timeline; the outcome.
import { useEffect, useMemo, useRef, useState } from 'preact/hooks';
import type uPlot from 'uplot';
import { eventWords } from '../graph';
import { Plot } from '../plot';
import { useFrame, useStore } from '../hooks';
import type { Job, Store } from '../store';
import { PolicyGraph } from './policy';
import { JobLine, ShiftInputs } from './shell';

export const LIVE_SECS = 20;

function limitLines(get: () => { fm: number; bound: number }): uPlot.Plugin {
  return {
    hooks: {
      draw: (u: uPlot) => {
        const { fm, bound } = get();
        const ctx = u.ctx;
        const { left, width } = u.bbox;
        ctx.save();
        for (const [v, color, dash] of [
          [fm, '#b8620b', [6, 4]],
          [-fm, '#b8620b', [6, 4]],
          [bound, '#c0392b', []],
          [-bound, '#c0392b', []],
        ] as [number, string, number[]][]) {
          const y = u.valToPos(v, 'y', true);
          ctx.strokeStyle = color;
          ctx.lineWidth = 1.5 * devicePixelRatio;
          ctx.setLineDash(dash.map((d) => d * devicePixelRatio));
          ctx.beginPath();
          ctx.moveTo(left, y);
          ctx.lineTo(left + width, y);
          ctx.stroke();
        }
        ctx.restore();
      },
    },
  };
}

/** What an executor event says, in words. */
export function eventLine(e: Record<string, any>): string {
  switch (e.type) {
    case 'node_started':
      return `${e.node} started (${String(e.kind).replace(/_/g, ' ')})`;
    case 'funnel_started':
      return `${e.node}: funnelling into the contact`;
    case 'node_ended':
      return `${e.node} ended on ${eventWords(e.event)}`;
    case 'servoed':
      return `${e.node}: visual servo, ${e.looks} looks, slid ${(e.moved_m * 1000).toFixed(1)} mm — ${e.report}`;
    case 'recovered':
      return `${e.node}: the correction's recovery replayed, its EC motion starts`;
    case 'correction_requested':
      return `asked for a correction at ${e.node}: expected ${eventWords(e.expected)}`;
    case 'released':
      return 'let go of the part';
    case 'finished':
      return 'finished';
    default:
      return e.type ?? JSON.stringify(e);
  }
}

function LiveForce({ store }: { store: Store }) {
  const task = store.s.status?.task;
  const limits = useRef({ fm: 5, bound: 6.5 });
  limits.current = { fm: task?.wrench_limit_n ?? 5, bound: task?.force_bound_n ?? 6.5 };
  const plot = useRef<uPlot | null>(null);
  const seen = useRef(-1);
  const opts = useMemo(
    () => ({
      height: 220,
      title: 'Force at the wrist, per axis (N): F_m dashed, F_m + 30 % solid',
      scales: { x: { time: false }, y: { range: (_u: uPlot, lo: number, hi: number) => [Math.min(lo, -limits.current.bound * 1.2), Math.max(hi, limits.current.bound * 1.2)] as [number, number] } },
      axes: [{ label: 'robot time, s', size: 40 }, { label: 'N', size: 50 }],
      series: [
        { label: 't, s' },
        { label: 'Fx', stroke: '#c0392b', width: 1.5 },
        { label: 'Fy', stroke: '#1b7f3a', width: 1.5 },
        { label: 'Fz', stroke: '#2c6fbb', width: 1.5 },
      ],
      plugins: [limitLines(() => limits.current)],
      cursor: { drag: { x: false, y: false } },
    }),
    [],
  );
  // Once per frame, and only when telemetry came in: the ring's last 20 s.
  useFrame(() => {
    const u = plot.current;
    if (!u || seen.current === store.telemetryCount) return;
    seen.current = store.telemetryCount;
    const [t, fx, fy, fz] = store.telemetry.window(LIVE_SECS);
    u.setData([t, fx, fy, fz]);
  });
  const empty = useMemo(() => [[], [], [], []] as unknown as uPlot.AlignedData, []);
  return <Plot opts={opts as never} data={empty} onReady={(u) => (plot.current = u)} label="Live force per axis with the wrench limit and its tolerance" />;
}

function Outcome({ job }: { job: Job }) {
  const ex = job.result?.execution;
  const o = ex?.outcome;
  if (!ex) return null;
  return (
    <section class={`panel outcome ${o?.success ? 'ok' : 'bad'}`} aria-labelledby="out-h" data-outcome={o?.success ? 'success' : 'failure'}>
      <h3 id="out-h">{o?.success ? 'Success' : 'Did not succeed'}: execution {ex.id} on {ex.variant}, seed {ex.seed}</h3>
      <ul>
        {o && (
          <li>
            largest force {Number(o.max_force_n).toFixed(2)} N ({(Number(o.max_force_ratio) * 100).toFixed(0)} % of F_m) · {Number(o.sim_secs).toFixed(1)} s robot time ·
            nodes run {(o.nodes_run ?? []).join(' → ')}
          </li>
        )}
        {(o?.stages ?? []).map((s: { stage: string; reached: boolean }) => (
          <li key={s.stage}>
            {s.stage}: {s.reached ? 'reached' : 'not reached'}
          </li>
        ))}
        {ex.failure && <li>why: {ex.failure}</li>}
        {o?.aligned && (
          <li>
            the camera found the board moved by {Number(o.aligned.shift_mm).toFixed(1)} mm and {Number(o.aligned.turn_deg).toFixed(1)}°
          </li>
        )}
      </ul>
    </section>
  );
}

export function RunView({ store }: { store: Store }) {
  useStore(store);
  const s = store.s;
  const versions = s.policies;
  const [pick, setPick] = useState<number | null>(null);
  const id = pick ?? versions.at(-1)?.id ?? null;
  const policy = id !== null ? s.policyGraphs[id] : null;
  const tasks = s.tasks;
  const task = tasks.find((t) => t.name === (policy?.task ?? s.status?.task?.task));
  const [variant, setVariant] = useState('');
  const [seed, setSeed] = useState(0);
  const [moved, setMoved] = useState(false);
  const [shift, setShift] = useState({ x: 6, y: 0, yaw: 0 });
  useEffect(() => {
    if (id !== null) void store.policyGraph(id);
  }, [id]);
  // The run started here, or one running on the cell now (from another page, before a reload).
  const running = s.status?.job;
  const job =
    store.followed('run') ?? (running?.kind === 'execution' ? (s.jobs[running.id] ?? running) : null);
  const runningNow = job && (job.state === 'running' || job.state === 'finishing');
  const events = job?.log ?? [];
  const active = runningNow ? (events.filter((e) => e.type === 'node_started').at(-1)?.node ?? null) : null;
  const run = async () => {
    if (id === null) return;
    const body = {
      policy_id: id,
      variant: variant || null,
      seed,
      fixture_shift: moved ? [shift.x / 100, shift.y / 100, shift.yaw] : null,
    };
    const j = await store.startJob('run', `run policy id ${id} on ${variant || 'its variant'}, seed ${seed}`, '/api/v1/executions', body);
    if (j) store.set({ follow: { ...store.s.follow, [`policy-of-${j.id}`]: id } });
  };
  return (
    <div class="view run-view">
      <h2 class="view-title">Run</h2>
      <section class="panel" aria-labelledby="runp-h">
        <h2 id="runp-h">Run a policy on the cell</h2>
        <div class="row">
          <label>
            Policy
            <select value={id ?? ''} onChange={(e) => setPick(Number((e.target as HTMLSelectElement).value))}>
              {versions.map((v) => (
                <option key={v.id} value={v.id}>
                  {v.name} v{v.version} (id {v.id})
                </option>
              ))}
            </select>
          </label>
          <label>
            Variant
            <select value={variant} onChange={(e) => setVariant((e.target as HTMLSelectElement).value)}>
              <option value="">the one loaded</option>
              {task?.variants.map((v) => (
                <option key={v.name} value={v.name}>
                  {v.name}
                </option>
              ))}
            </select>
          </label>
          <label>
            Seed
            <input type="number" min={0} value={seed} onInput={(e) => setSeed(Number((e.target as HTMLInputElement).value))} />
          </label>
          <label class="check">
            <input type="checkbox" checked={moved} onChange={(e) => setMoved((e.target as HTMLInputElement).checked)} /> move the board
          </label>
          {moved && <ShiftInputs shift={shift} onChange={setShift} />}
          <button class="primary" disabled={id === null || !!runningNow} onClick={() => void run()}>
            ▶ Run
          </button>
          <button disabled={!runningNow} onClick={() => void store.act('stop the run', () => store.api.post(`/api/v1/jobs/${job!.id}/cancel`))}>
            ■ Stop
          </button>
        </div>
        <JobLine job={job} what="Run" />
      </section>
      <div class="run-cols">
        <div>
          <LiveForce store={store} />
          {job && (job.state === 'succeeded' || job.state === 'failed') && <Outcome job={job} />}
          <section class="panel" aria-labelledby="tl-h">
            <h3 id="tl-h">Events</h3>
            {events.length === 0 ? (
              <p class="muted">{runningNow ? 'starting…' : 'no run yet'}</p>
            ) : (
              <ol class="timeline">
                {events.map((e, i) => (
                  <li key={i}>
                    <span class="t">{typeof e.time_secs === 'number' ? `${e.time_secs.toFixed(2)} s` : ''}</span> {eventLine(e)}
                  </li>
                ))}
              </ol>
            )}
          </section>
        </div>
        <div class="graph-wrap" tabIndex={0} aria-label="The running policy's graph">
          {policy ? <PolicyGraph policy={policy} active={active} diff={null} /> : <p class="muted">no policy</p>}
        </div>
      </div>
    </div>
  );
}
