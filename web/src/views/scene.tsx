// The cell as it is: the scene and wrist cameras (~10 Hz), the active primitive and the
// contact state over them, the F/T reading against the wrench limit; loading a task.
import { useEffect, useRef, useState } from 'preact/hooks';
import { EC_NAMES } from '../graph';
import { useFrame, useStore } from '../hooks';
import type { Store } from '../store';
import { ShiftInputs } from './shell';

/** The node a running execution is in, from its job's log (what the overlay says). */
export function runningNode(store: Store): { node: string; kind: string } | null {
  const jobs = Object.values(store.s.jobs).filter((j) => j.kind === 'execution' && j.state === 'running');
  const j = jobs.at(-1);
  const started = j?.log?.filter((e) => e.type === 'node_started').at(-1);
  return started ? { node: String(started.node), kind: String(started.kind) } : null;
}

/** Keeps an <img> showing the camera, one request at a time, at most every `ms`. */
function useCamera(store: Store, camera: string, w: number, h: number, ms: number) {
  const [url, setUrl] = useState<string | null>(null);
  const [fps, setFps] = useState<number | null>(null);
  useEffect(() => {
    let alive = true;
    let last: string | null = null;
    let frames = 0;
    let t0 = performance.now();
    const tick = async () => {
      while (alive) {
        if (document.hidden) {
          // A tab nobody looks at asks the cell for no pictures.
          await new Promise((r) => setTimeout(r, 500));
          continue;
        }
        const start = performance.now();
        const u = await store.snapshotUrl(camera, w, h);
        if (!alive) {
          if (u) URL.revokeObjectURL(u);
          break;
        }
        if (u) {
          setUrl(u);
          if (last) URL.revokeObjectURL(last);
          last = u;
          frames++;
        }
        const now = performance.now();
        if (now - t0 > 1000) {
          setFps((1000 * frames) / (now - t0));
          frames = 0;
          t0 = now;
        }
        const wait = Math.max(0, ms - (performance.now() - start));
        await new Promise((r) => setTimeout(r, u ? wait : 1000));
      }
    };
    void tick();
    return () => {
      alive = false;
      if (last) URL.revokeObjectURL(last);
    };
  }, [camera, w, h, ms]);
  return { url, fps };
}

export function ForceGauge({ store }: { store: Store }) {
  const fill = useRef<HTMLDivElement>(null);
  const text = useRef<HTMLSpanElement>(null);
  const axes = useRef<HTMLSpanElement>(null);
  const task = store.s.status?.task;
  const limit = task?.wrench_limit_n ?? 5;
  const bound = task?.force_bound_n ?? limit * 1.3;
  const hard = task?.hard_limit_n ?? 3 * limit;
  // The bar spans twice the bound: F_m and the tolerance stay readable (the hard stop is said).
  const full = 2 * bound;
  useFrame(() => {
    const w = store.latest?.wrench;
    if (!w || !fill.current || !text.current || !axes.current) return;
    const f = Math.hypot(w[0], w[1], w[2]);
    fill.current.style.width = `${Math.min(100, (100 * f) / full)}%`;
    fill.current.className = f > bound ? 'fill over' : f > limit ? 'fill near' : 'fill';
    // Not by colour only: the words say it too.
    text.current.textContent = `${f.toFixed(1)} N${f > bound ? ' — over the bound' : f > limit ? ' — above F_m' : ''}`;
    axes.current.textContent = `Fx ${w[0].toFixed(1)} · Fy ${w[1].toFixed(1)} · Fz ${w[2].toFixed(1)} N · τ ${Math.hypot(w[3], w[4], w[5]).toFixed(2)} N·m`;
  });
  const at = (x: number) => `${Math.min(100, (100 * x) / full)}%`;
  return (
    <div class="gauge" role="group" aria-label="Force at the wrist">
      <div class="gauge-head">
        <span>Force at the wrist</span> <span ref={text} class="gauge-value">— N</span>
      </div>
      <div class="gauge-bar">
        <div ref={fill} class="fill" />
        <div class="mark" style={{ left: at(limit) }} title={`F_m ${limit} N`}>
          <span>F_m {limit.toFixed(0)} N</span>
        </div>
        <div class="mark bound" style={{ left: at(bound) }} title={`F_m + 30 % = ${bound.toFixed(1)} N`}>
          <span class="below">+30 % ({bound.toFixed(1)} N)</span>
        </div>
        <span class="gauge-end">{full.toFixed(0)} N · the robot stops at {hard.toFixed(0)} N</span>
      </div>
      <span ref={axes} class="gauge-axes">
        waiting for telemetry…
      </span>
    </div>
  );
}

function CellPanel({ store }: { store: Store }) {
  const s = store.s;
  const loaded = s.status?.task;
  const [task, setTask] = useState(loaded?.task ?? 'insertion_puzzle');
  const [variant, setVariant] = useState(loaded?.variant ?? '');
  const [seed, setSeed] = useState(0);
  const [shift, setShift] = useState({ x: 6, y: 0, yaw: 0 });
  // Follows what the cell has loaded until the technician picks something else.
  const touched = useRef(false);
  useEffect(() => {
    if (!touched.current && loaded) {
      setTask(loaded.task);
      setVariant(loaded.variant);
    }
  }, [loaded?.task, loaded?.variant]);
  const t = s.tasks.find((x) => x.name === task);
  const load = async () => {
    const r = await store.act(`load ${task}${variant ? ` / ${variant}` : ''}`, () =>
      store.api.post('/api/v1/cell/load', { task, variant: variant || null, seed }),
    );
    if (r) store.notice('ok', `Loaded ${task.replace(/_/g, ' ')}${variant ? ` / ${variant}` : ''}.`);
    void store.refreshStatus();
  };
  const move = async () => {
    const r = await store.act('move the board', () =>
      store.api.post('/api/v1/cell/perturb', { fixture_shift: [shift.x / 100, shift.y / 100, shift.yaw] }),
    );
    if (r) store.notice('ok', `Moved the fixtures by ${shift.x} cm, ${shift.y} cm, ${shift.yaw}°.`);
  };
  return (
    <section class="panel" aria-labelledby="cell-h">
      <h2 id="cell-h">Cell</h2>
      <div class="row">
        <label>
          Task
          <select
            value={task}
            onChange={(e) => {
              touched.current = true;
              setTask((e.target as HTMLSelectElement).value);
              setVariant('');
            }}
          >
            {s.tasks.map((x) => (
              <option key={x.name} value={x.name}>
                {x.name.replace(/_/g, ' ')}
              </option>
            ))}
          </select>
        </label>
        <label>
          Variant
          <select
            value={variant}
            onChange={(e) => {
              touched.current = true;
              setVariant((e.target as HTMLSelectElement).value);
            }}
          >
            <option value="">its demonstration's ({t?.demo_variant ?? '…'})</option>
            {t?.variants.map((v) => (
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
        <button onClick={() => void load()}>Load</button>
        <button
          onClick={async () => {
            const r = await store.act('stage the start again', () => store.api.post('/api/v1/cell/reset'));
            if (r) store.notice('ok', 'The start is staged again: the part is back in the hand.');
          }}
        >
          Reset start
        </button>
      </div>
      {t && <p class="muted">{t.description}</p>}
      <div class="row">
        <span>Move the board by</span>
        <ShiftInputs shift={shift} onChange={setShift} />
        <button onClick={() => void move()}>Move</button>
      </div>
    </section>
  );
}

function Overlay({ store }: { store: Store }) {
  const node = runningNode(store);
  const contactRef = useRef<HTMLSpanElement>(null);
  useFrame(() => {
    const w = store.latest?.wrench;
    if (!w || !contactRef.current) return;
    const f = Math.hypot(w[0], w[1], w[2]);
    const c = f > 1.5 ? 'in contact' : 'free';
    if (contactRef.current.textContent !== c) contactRef.current.textContent = c;
  });
  return (
    <div class="overlay">
      <span class="chip">{node ? `${node.node} · ${EC_NAMES[node.kind] ?? node.kind}` : 'no policy running'}</span>
      <span class="chip" ref={contactRef}>
        …
      </span>
    </div>
  );
}

export function SceneCamera({ store }: { store: Store }) {
  const cam = useCamera(store, 'scene', 640, 480, 100);
  return (
    <figure class="cam">
      {cam.url ? <img src={cam.url} alt="The cell seen from the front camera" /> : <div class="cam-wait">waiting for the scene camera…</div>}
      <figcaption>Scene · {cam.fps === null ? '…' : `${cam.fps.toFixed(1)} fps`}</figcaption>
      <Overlay store={store} />
    </figure>
  );
}

export function WristCamera({ store }: { store: Store }) {
  const cam = useCamera(store, 'wrist', 320, 240, 100);
  return (
    <figure class="cam wrist">
      {cam.url ? <img src={cam.url} alt="What the wrist camera sees" /> : <div class="cam-wait">waiting for the wrist camera…</div>}
      <figcaption>Wrist camera · {cam.fps === null ? '…' : `${cam.fps.toFixed(1)} fps`}</figcaption>
    </figure>
  );
}

export function Cameras({ store, small = false }: { store: Store; small?: boolean }) {
  return (
    <div class={small ? 'cameras small' : 'cameras'}>
      <SceneCamera store={store} />
      <WristCamera store={store} />
    </div>
  );
}

export function SceneView({ store }: { store: Store }) {
  useStore(store);
  const st = store.s.status;
  return (
    <div class="view scene-view">
      <h2 class="view-title">Scene</h2>
      <div class="scene-grid">
        <SceneCamera store={store} />
        <div>
          <WristCamera store={store} />
          <ForceGauge store={store} />
          <p class="muted">
            {st
              ? `TCP at (${st.ee_position_m.map((x) => (x * 100).toFixed(1)).join(', ')}) cm · robot time ${st.time_secs.toFixed(1)} s${st.recording ? ` · recording ${st.recording}` : ''}`
              : 'waiting for the cell…'}
          </p>
          <CellPanel store={store} />
        </div>
      </div>
    </div>
  );
}
