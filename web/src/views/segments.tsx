// The segment review, as the paper's Fig. 3: force with its TVD, gripper, position and speed
// over time; the candidate boundaries coloured by source (solid: kept, dashed: dropped); the
// segments as a bar with their fitted constraint. Drag a boundary, merge, split, relabel, undo,
// approve — every edit a revision on the server; a refused one is said beside it.
import { useEffect, useMemo, useRef, useState } from 'preact/hooks';
import type uPlot from 'uplot';
import { ApiError, refusalWords } from '../api';
import { EC_COLORS, EC_NAMES } from '../graph';
import type { ViewId } from '../main';
import { Plot } from '../plot';
import { useStore } from '../hooks';
import {
  boundaries,
  type Candidate,
  dragEdit,
  editWords,
  mergeEdit,
  relabelEdit,
  type Segment,
  type SegmentEdit,
  SOURCE_COLORS,
  SOURCE_NAMES,
  splitEdit,
} from '../segments';
import type { Store } from '../store';

interface Fit {
  segment: number;
  model: string;
  text: string;
}
interface SegView {
  demonstration: { id: number; recording: string; task: string; variant: string; style: string };
  revision: { revision: number; segments: Segment[]; boundaries: Candidate[]; edit: Record<string, unknown>; author: string; approved_at: string | null };
  latest: number;
  approved: boolean;
  diagnostics: string[];
  fits: Fit[];
  plot: {
    time_secs: number[];
    force_n: number[];
    denoised_force_n: number[];
    gripper_g: number[];
    speed_m_s: number[];
    position_x_m: number[];
    position_y_m: number[];
    position_z_m: number[];
  };
}

/** Draws the candidate boundaries on a plot (a uPlot plugin). */
function boundaryPlugin(get: () => Candidate[]): uPlot.Plugin {
  return {
    hooks: {
      draw: (u: uPlot) => {
        const ctx = u.ctx;
        const { top, height } = u.bbox;
        ctx.save();
        for (const b of get()) {
          const x = u.valToPos(b.time_secs, 'x', true);
          ctx.strokeStyle = SOURCE_COLORS[b.source] ?? '#666';
          ctx.lineWidth = (b.survived ? 2 : 1.5) * devicePixelRatio;
          ctx.setLineDash(b.survived ? [] : [5 * devicePixelRatio, 4 * devicePixelRatio]);
          ctx.beginPath();
          ctx.moveTo(x, top);
          ctx.lineTo(x, top + height);
          ctx.stroke();
        }
        ctx.restore();
      },
    },
  };
}

const AXIS = { size: 64, space: 60, stroke: '#333', grid: { stroke: '#e6e6e6' }, ticks: { stroke: '#ccc' } };
const Y = { space: 16 };

function usePlots(view: SegView | null, candidates: { current: Candidate[] }) {
  return useMemo(() => {
    if (!view) return null;
    const p = view.plot;
    const t = p.time_secs;
    const sync = { key: 'segments' };
    const base = (_title: string, height: number) => ({
      height,
      cursor: { sync, drag: { x: false, y: false } },
      legend: { show: false },
      plugins: [boundaryPlugin(() => candidates.current)],
      scales: { x: { time: false } },
    });
    return [
      {
        key: 'force',
        label: 'Force magnitude over time, raw and denoised (TVD), newtons',
        opts: {
          ...base('Force, N', 130),
          axes: [{ ...AXIS, size: 24 }, { ...AXIS, ...Y, label: 'force, N' }],
          series: [{ label: 't, s' }, { label: 'force', stroke: '#9aa5b1', width: 1 }, { label: 'TVD', stroke: '#c0392b', width: 2 }],
        },
        data: [t, p.force_n, p.denoised_force_n],
      },
      {
        key: 'gripper',
        label: 'Gripper opening over time',
        opts: {
          ...base('Gripper', 70),
          axes: [{ ...AXIS, size: 24 }, { ...AXIS, ...Y, label: 'gripper' }],
          scales: { x: { time: false }, y: { range: [0, 1] as [number, number] } },
          series: [{ label: 't, s' }, { label: 'gripper', stroke: '#1b7f3a', width: 2 }],
        },
        data: [t, p.gripper_g],
      },
      {
        key: 'position',
        label: 'TCP position over time, centimetres from where it started (x red, y green, z blue)',
        opts: {
          ...base('Position, cm', 100),
          axes: [{ ...AXIS, size: 24 }, { ...AXIS, ...Y, label: 'Δ pos, cm' }],
          series: [
            { label: 't, s' },
            { label: 'x', stroke: '#c0392b', width: 1.5 },
            { label: 'y', stroke: '#1b7f3a', width: 1.5 },
            { label: 'z', stroke: '#2c6fbb', width: 1.5 },
          ],
        },
        // Relative to where the hand started: centimetres of motion, not of the table.
        data: [t, ...[p.position_x_m, p.position_y_m, p.position_z_m].map((a) => a.map((v) => (v - a[0]) * 100))],
      },
      {
        key: 'speed',
        label: 'TCP speed over time, centimetres per second',
        opts: {
          ...base('Speed, cm/s', 110),
          axes: [{ ...AXIS, size: 40, label: 'time, s' }, { ...AXIS, ...Y, label: 'speed, cm/s' }],
          scales: { x: { time: false }, y: { range: (_u: uPlot, _lo: number, hi: number) => [0, Math.max(1, Math.ceil(hi / 5) * 5)] as [number, number] } },
          series: [{ label: 't, s' }, { label: 'speed', stroke: '#6c3483', width: 1.5 }],
        },
        data: [t, p.speed_m_s.map((v) => v * 100)],
      },
    ];
    // The plot data is the demonstration's: edits change the segments, not the curves.
  }, [view?.demonstration.id]);
}

export function SegmentsView({ store, go }: { store: Store; go: (v: ViewId) => void }) {
  useStore(store);
  const demos = store.s.demonstrations;
  const [demoId, setDemoId] = useState<number | null>(null);
  const [view, setView] = useState<SegView | null>(null);
  const [selected, setSelected] = useState(0);
  const [refusal, setRefusal] = useState<{ what: string; why: string } | null>(null);
  const [busy, setBusy] = useState(false);
  const [splitAt, setSplitAt] = useState<number | null>(null);
  const [geom, setGeom] = useState({ left: 64, width: 800 });
  const [drag, setDrag] = useState<{ after: number; secs: number } | null>(null);
  const [history, setHistory] = useState<string[]>([]);
  const candidates = useRef<Candidate[]>([]);
  const plots = useRef<uPlot[]>([]);
  const barRef = useRef<HTMLDivElement>(null);

  // The one asked for (Teach's "review"), else the newest — then kept: a demonstration listed
  // later (a scripted run, another page) does not replace the one under review.
  const id = demoId ?? store.s.demo ?? demos.at(-1)?.id ?? null;
  const wanted = useRef<number | null>(null);
  useEffect(() => {
    if (id === null) return;
    if (demoId === null) setDemoId(id);
    if (store.s.demo !== id) store.set({ demo: id });
    wanted.current = id;
    setView(null);
    setSelected(0);
    setHistory([]);
    setRefusal(null);
    setSplitAt(null);
    setDrag(null);
    void store
      .act(`open the segmentation of demonstration ${id}`, () => store.api.get<SegView>(`/api/v1/demonstrations/${id}/segmentation`))
      .then((v) => {
        // A slower answer for a demonstration no longer shown is dropped.
        if (v && wanted.current === id) setView(v);
      });
  }, [id]);
  candidates.current = view?.revision.boundaries ?? [];
  useEffect(() => {
    for (const u of plots.current) u.redraw(false);
  }, [view?.revision.revision]);

  const segs = view?.revision.segments ?? [];
  const t0 = view?.plot.time_secs[0] ?? 0;
  const t1 = view?.plot.time_secs.at(-1) ?? 1;
  const xOf = (t: number) => ((t - t0) / Math.max(1e-9, t1 - t0)) * geom.width;
  const tOf = (px: number) => t0 + (px / Math.max(1, geom.width)) * (t1 - t0);
  const specs = usePlots(view, candidates);

  const edit = async (e: SegmentEdit | 'undo' | 'approve') => {
    if (!view || busy) return;
    const what = e === 'undo' ? 'undo the last edit' : e === 'approve' ? 'approve this segmentation' : editWords(e);
    setBusy(true);
    setRefusal(null);
    try {
      const path = `/api/v1/demonstrations/${view.demonstration.id}/segmentation`;
      const v =
        e === 'undo'
          ? await store.api.post<SegView>(`${path}/undo`)
          : e === 'approve'
            ? await store.api.post<SegView>(`${path}/approve`)
            : await store.api.post<SegView>(`${path}/edits`, e);
      setView(v);
      setHistory((h) => [...h, `revision ${v.revision.revision}: ${what}`]);
      if (e === 'approve') store.notice('ok', `Approved revision ${v.revision.revision}: augmentation will build on it.`);
      setSelected((s) => Math.min(s, v.revision.segments.length - 1));
    } catch (err) {
      setRefusal({ what, why: refusalWords(err) });
      if (!(err instanceof ApiError) || err.status !== 422) store.notice('error', refusalWords(err), what);
    } finally {
      setBusy(false);
    }
  };

  // Dragging a boundary on the bar.
  const onPointerMove = (ev: PointerEvent) => {
    if (!drag || !barRef.current) return;
    const r = barRef.current.getBoundingClientRect();
    setDrag({ ...drag, secs: Math.min(t1, Math.max(t0, tOf(ev.clientX - r.left))) });
  };
  const onPointerUp = () => {
    if (!drag) return;
    const e = dragEdit(segs, drag.after, drag.secs);
    setDrag(null);
    if (e) void edit(e);
  };

  const ready = (u: uPlot) => {
    plots.current = [...plots.current.filter((p) => p.root.isConnected), u];
    const over = u.over;
    const measure = () => setGeom({ left: over.offsetLeft, width: over.clientWidth });
    measure();
    u.hooks.setSize = [...(u.hooks.setSize ?? []), measure];
    u.hooks.setCursor = [
      ...(u.hooks.setCursor ?? []),
      (p: uPlot) => {
        const i = p.cursor.idx;
        if (i !== null && i !== undefined) setSplitAt(p.data[0][i]);
      },
    ];
  };

  if (id === null)
    return (
      <div class="view">
        <h2 class="view-title">Segments</h2>
        <p>No demonstration yet. <button onClick={() => go('teach')}>Record one in Teach →</button></p>
      </div>
    );
  const sel = segs[selected];
  const fitOf = (i: number) => view?.fits.find((f) => f.segment === i);
  const segColor = (i: number) => {
    const f = fitOf(i);
    return f ? (EC_COLORS[f.model] ?? '#777') : segs[i]?.label === 'free_space' ? EC_COLORS.free_space : '#777';
  };
  // Where the cursor was over the plots, if that is inside the selected segment; else its middle.
  const inside = sel && splitAt !== null && splitAt > sel.start_secs && splitAt < sel.end_secs;
  const at = inside ? splitAt! : sel ? (sel.start_secs + sel.end_secs) / 2 : 0;
  return (
    <div class="view segments-view">
      <h2 class="view-title">Segments</h2>
      <div class="row">
        <label>
          Demonstration
          <select value={id} onChange={(e) => setDemoId(Number((e.target as HTMLSelectElement).value))}>
            {demos.map((d) => (
              <option key={d.id} value={d.id}>
                {d.id} · {d.recording} · {d.variant} · {d.style}
              </option>
            ))}
          </select>
        </label>
        {view && (
          <span class={view.approved ? 'pill ok' : 'pill'} role="status">
            revision {view.revision.revision} of {view.latest}
            {view.approved ? ' · approved' : ' · not approved'}
          </span>
        )}
      </div>
      {view?.diagnostics.map((d) => (
        <p class="muted" key={d}>
          {d}
        </p>
      ))}
      <div class="legend" aria-label="Boundary sources">
        {Object.entries(SOURCE_NAMES).map(([k, n]) => (
          <span key={k}>
            <i style={{ background: SOURCE_COLORS[k] }} /> {n}
          </span>
        ))}
        <span>solid: kept · dashed: dropped</span>
      </div>
      <div class="legend" aria-label="Plotted series">
        <span><i style={{ background: '#9aa5b1' }} /> force</span>
        <span><i style={{ background: '#c0392b' }} /> force, TVD</span>
        <span><i style={{ background: '#1b7f3a' }} /> gripper</span>
        <span>position from the start: <i style={{ background: '#c0392b' }} /> x <i style={{ background: '#1b7f3a' }} /> y <i style={{ background: '#2c6fbb' }} /> z</span>
        <span><i style={{ background: '#6c3483' }} /> speed</span>
      </div>
      {specs?.map((p) => (
        <Plot key={`${view!.demonstration.id}-${p.key}`} opts={p.opts as never} data={p.data as never} onReady={ready} label={p.label} />
      ))}
      {view && (
        <div class="segbar-wrap" style={{ paddingLeft: `${geom.left}px` }}>
          <div
            class="segbar"
            ref={barRef}
            style={{ width: `${geom.width}px` }}
            onPointerMove={onPointerMove as never}
            onPointerUp={onPointerUp}
            aria-label="Segments"
            role="group"
          >
            {segs.map((s, i) => {
              const x0 = xOf(s.start_secs);
              const x1 = xOf(i + 1 < segs.length ? segs[i + 1].start_secs : s.end_secs);
              const f = fitOf(i);
              return (
                <button
                  key={`${i}-${s.start}`}
                  class={i === selected ? 'seg-block selected' : 'seg-block'}
                  style={{ left: `${x0}px`, width: `${Math.max(2, x1 - x0)}px`, background: segColor(i) }}
                  onClick={() => setSelected(i)}
                  aria-pressed={i === selected}
                  title={f?.text}
                >
                  <span>{i + 1}</span>
                  <span class="seg-name">{EC_NAMES[f?.model ?? s.label] ?? s.label}</span>
                  <span class="sr-only">
                    , segment {i + 1}, {s.start_secs.toFixed(2)} to {s.end_secs.toFixed(2)} s
                  </span>
                </button>
              );
            })}
            {boundaries(segs).map((b) => {
              const secs = drag?.after === b.after ? drag.secs : b.secs;
              return (
                <div
                  key={`b${b.after}`}
                  class={drag?.after === b.after ? 'handle dragging' : 'handle'}
                  style={{ left: `${xOf(secs)}px` }}
                  role="slider"
                  tabIndex={0}
                  aria-label={`Boundary after segment ${b.after + 1}`}
                  aria-valuemin={t0}
                  aria-valuemax={t1}
                  aria-valuenow={Number(secs.toFixed(2))}
                  aria-valuetext={`${secs.toFixed(2)} s`}
                  onPointerDown={(e) => {
                    barRef.current?.setPointerCapture(e.pointerId);
                    setDrag({ after: b.after, secs: b.secs });
                  }}
                  onKeyDown={(e) => {
                    const step = e.shiftKey ? 0.5 : 0.1;
                    if (e.key === 'ArrowLeft' || e.key === 'ArrowRight') {
                      e.preventDefault();
                      const cur = drag?.after === b.after ? drag.secs : b.secs;
                      setDrag({ after: b.after, secs: cur + (e.key === 'ArrowLeft' ? -step : step) });
                    } else if (e.key === 'Enter' && drag?.after === b.after) {
                      e.preventDefault();
                      onPointerUp();
                    } else if (e.key === 'Escape') setDrag(null);
                  }}
                  onBlur={() => {
                    // A keyboard move not confirmed with Enter is dropped, not left showing.
                    if (drag?.after === b.after) setDrag(null);
                  }}
                />
              );
            })}
          </div>
        </div>
      )}
      {sel && (
        <section class="panel" aria-labelledby="sel-h">
          <h3 id="sel-h">
            Segment {selected + 1}: {EC_NAMES[fitOf(selected)?.model ?? sel.label]} · {sel.start_secs.toFixed(2)}–{sel.end_secs.toFixed(2)} s
          </h3>
          <p class="muted">
            {fitOf(selected)?.text ?? ''} · labelled {EC_NAMES[sel.label]} · mean force {(sel.mean_force_n ?? 0).toFixed(1)} N · moved{' '}
            {((sel.displacement_m ?? 0) * 100).toFixed(1)} cm · turned {(((sel.rotation_rad ?? 0) * 180) / Math.PI).toFixed(0)}°
          </p>
          <div class="row toolbar">
            <button disabled={busy || selected >= segs.length - 1} onClick={() => void edit(mergeEdit(selected))}>
              Merge with segment {selected + 2}
            </button>
            <button disabled={busy} onClick={() => void edit(splitEdit(selected, at))}>
              Split at {at.toFixed(2)} s
            </button>
            <button disabled={busy} onClick={() => { const e = relabelEdit(segs, selected); if (e) void edit(e); }}>
              Mark as {sel.label === 'free_space' ? 'in contact' : 'free space'}
            </button>
            <button disabled={busy || view?.revision.edit.base === null} onClick={() => void edit('undo')}>
              Undo
            </button>
            <button class="primary" disabled={busy || view?.approved} onClick={() => void edit('approve')}>
              {view?.approved ? 'Approved' : 'Approve'}
            </button>
            {view?.approved && (
              <button
                onClick={() => {
                  store.set({ demo: view.demonstration.id });
                  go('augment');
                }}
              >
                Augment →
              </button>
            )}
          </div>
          {refusal && (
            <p class="refusal" role="alert">
              Tried to {refusal.what}: {refusal.why}
            </p>
          )}
          <p class="muted">Drag a boundary on the bar (or focus it and use ←/→, then Enter); the split point follows the cursor over the plots.</p>
        </section>
      )}
      {history.length > 0 && (
        <section class="panel" aria-labelledby="hist-h">
          <h3 id="hist-h">This session's edits</h3>
          <ol>
            {history.map((h) => (
              <li key={h}>{h}</li>
            ))}
          </ol>
        </section>
      )}
    </div>
  );
}
