// Teaching by guiding: the keyboard, the on-screen pad (pointer) and a gamepad move the
// teaching hand (velocity targets re-sent every 100 ms while held; the server lets go 0.3 s
// after the last); record / stop a guided demonstration; or run the task's scripted one.
import { useEffect, useRef, useState } from 'preact/hooks';
import { refusalWords } from '../api';
import { isMotion, KEYS, SPEEDS, velocityOf } from '../guiding';
import type { ViewId } from '../main';
import { useFrame, useStore } from '../hooks';
import type { Store } from '../store';
import { Cameras, ForceGauge } from './scene';
import { JobLine, Progress } from './shell';

const PAD: { code: string; label: string; name: string }[] = [
  { code: 'KeyW', label: 'W', name: 'forward (+x)' },
  { code: 'KeyS', label: 'S', name: 'back (−x)' },
  { code: 'KeyA', label: 'A', name: 'left (+y)' },
  { code: 'KeyD', label: 'D', name: 'right (−y)' },
  { code: 'KeyR', label: 'R', name: 'up (+z)' },
  { code: 'KeyF', label: 'F', name: 'down (−z)' },
  { code: 'KeyJ', label: 'J', name: 'roll +' },
  { code: 'KeyL', label: 'L', name: 'roll −' },
  { code: 'KeyI', label: 'I', name: 'pitch +' },
  { code: 'KeyK', label: 'K', name: 'pitch −' },
  { code: 'KeyU', label: 'U', name: 'yaw +' },
  { code: 'KeyO', label: 'O', name: 'yaw −' },
];

function Guide({ store }: { store: Store }) {
  const held = useRef(new Set<string>());
  const [speed, setSpeed] = useState(1);
  const [shown, setShown] = useState<string[]>([]);
  const [gripperOpen, setGripperOpen] = useState<boolean | null>(null);
  const lastPadButton = useRef(false);
  const sending = useRef(false);
  /** Requests waiting for the one in flight: a newer motion replaces a waiting motion; a stop,
   * a let-go or a gripper command is never dropped. */
  const queue = useRef<{ body: Record<string, unknown>; what: string }[]>([]);
  const refused = useRef(0);

  const send = async (body: Record<string, unknown>, what: string) => {
    if (sending.current) {
      const q = queue.current;
      if (isMotion(body) && q.length > 0 && isMotion(q[q.length - 1].body)) q[q.length - 1] = { body, what };
      else q.push({ body, what });
      return;
    }
    sending.current = true;
    try {
      await store.api.post('/api/v1/cell/guide', body);
    } catch (e) {
      // One message per refusal streak, not ten a second.
      if (Date.now() - refused.current > 3000) {
        refused.current = Date.now();
        store.notice('error', refusalWords(e), what);
      }
    } finally {
      sending.current = false;
      const next = queue.current.shift();
      if (next) void send(next.body, next.what);
    }
  };
  /** Lets go of the hand: a stop, and outside a recording the guiding job ends (the cell is free). */
  const letGo = () => {
    const job = store.s.status?.job;
    if (job?.kind === 'guiding' && job.state === 'running') void send({ stop: true }, 'let go of the hand');
    else void send({ linear_m_s: [0, 0, 0] }, 'stop the hand');
  };
  const toggleGripper = () => {
    const g = store.latest?.gripper ?? 1;
    const open = g < 0.5;
    setGripperOpen(open);
    void send({ gripper: open ? 1 : 0 }, open ? 'open the gripper' : 'close the gripper');
  };
  const update = () => setShown([...held.current]);

  useEffect(() => {
    const down = (e: KeyboardEvent) => {
      const t = e.target as HTMLElement;
      if (t.tagName === 'INPUT' || t.tagName === 'SELECT' || t.tagName === 'TEXTAREA') return;
      // Ctrl/Cmd/Alt + a key is the browser's or the system's, never a motion (and a key held
      // with Cmd on macOS gets no keyup: it would never stop).
      if (e.ctrlKey || e.metaKey || e.altKey) return;
      if (KEYS[e.code]) {
        e.preventDefault();
        held.current.add(e.code);
        update();
      } else if (e.code === 'KeyG' && !e.repeat) {
        toggleGripper();
      } else if (['Digit1', 'Digit2', 'Digit3'].includes(e.code)) {
        setSpeed(Number(e.code.slice(5)) - 1);
      }
    };
    const up = (e: KeyboardEvent) => {
      if (e.key === 'Meta') held.current.clear();
      if (held.current.delete(e.code) || e.key === 'Meta') {
        update();
        if (held.current.size === 0) letGo();
      }
    };
    const blur = () => {
      held.current.clear();
      update();
    };
    addEventListener('keydown', down);
    addEventListener('keyup', up);
    addEventListener('blur', blur);
    // The e-stop: nothing held moves the hand again after the recovery.
    store.onEstop.add(blur);
    return () => {
      store.onEstop.delete(blur);
      removeEventListener('keydown', down);
      removeEventListener('keyup', up);
      removeEventListener('blur', blur);
    };
  }, []);

  // Re-send the held motion every 100 ms (the server's dead-man lets go after 0.3 s).
  useEffect(() => {
    const id = setInterval(() => {
      if (store.s.status?.mode === 'stopped' || store.latest?.mode === 'stopped') {
        held.current.clear();
        return;
      }
      const v = velocityOf(held.current, SPEEDS[speed]);
      if (v) void send(v, 'move the hand');
    }, 100);
    return () => clearInterval(id);
  }, [speed]);

  // A gamepad, where one is plugged in: left stick x/y, right stick z and yaw, A toggles the gripper.
  const padState = useRef({ t: 0 });
  useFrame((now) => {
    const pads = typeof navigator.getGamepads === 'function' ? navigator.getGamepads() : [];
    const pad = [...pads].find((p) => p && p.connected);
    if (!pad) return;
    const dz = (x: number) => (Math.abs(x) < 0.15 ? 0 : x);
    const [lx, ly, rx, ry] = [dz(pad.axes[0] ?? 0), dz(pad.axes[1] ?? 0), dz(pad.axes[2] ?? 0), dz(pad.axes[3] ?? 0)];
    const a = !!pad.buttons[0]?.pressed;
    if (a && !lastPadButton.current) toggleGripper();
    lastPadButton.current = a;
    if (now - padState.current.t < 100) return;
    padState.current.t = now;
    const s = SPEEDS[speed];
    if (lx || ly || rx || ry)
      void send(
        { linear_m_s: [-ly * s.m_s, -lx * s.m_s, -ry * s.m_s], angular_deg_s: [0, 0, -rx * s.deg_s] },
        'move the hand (gamepad)',
      );
  });

  const press = (code: string) => {
    held.current.add(code);
    update();
  };
  const release = (code: string) => {
    if (held.current.delete(code)) {
      update();
      if (held.current.size === 0) letGo();
    }
  };
  return (
    <section class="panel" aria-labelledby="guide-h">
      <h2 id="guide-h">Guide the hand</h2>
      <p class="muted">
        Keys W/S A/D R/F move along x, y, z; J/L I/K U/O turn; 1–3 set the speed; G opens or closes
        the gripper. Hold a key (or a pad button) to move. A gamepad works where one is plugged in.
      </p>
      <div class="row">
        <span>Speed:</span>
        {SPEEDS.map((s, i) => (
          <button key={s.name} class={i === speed ? 'seg active' : 'seg'} aria-pressed={i === speed} onClick={() => setSpeed(i)}>
            {i + 1} · {s.name} ({(s.m_s * 100).toFixed(0)} cm/s)
          </button>
        ))}
        <button onClick={toggleGripper}>Gripper: {gripperOpen === null ? 'toggle' : gripperOpen ? 'close' : 'open'} (G)</button>
      </div>
      <div class="pad" role="group" aria-label="Jog pad">
        {PAD.map((p) => (
          <button
            key={p.code}
            class={shown.includes(p.code) ? 'jog held' : 'jog'}
            title={`Moves ${p.name} while held`}
            onPointerDown={(e) => {
              (e.target as HTMLElement).setPointerCapture(e.pointerId);
              press(p.code);
            }}
            onPointerUp={() => release(p.code)}
            onPointerCancel={() => release(p.code)}
            onKeyDown={(e) => {
              if (e.key === 'Enter' && !e.repeat) press(p.code);
            }}
            onKeyUp={(e) => {
              if (e.key === 'Enter') release(p.code);
            }}
            onBlur={() => release(p.code)}
          >
            <kbd>{p.label}</kbd> {p.name}
          </button>
        ))}
      </div>
      <p role="status" class="muted">
        {shown.length ? `moving: ${shown.map((c) => c.replace('Key', '')).join(' + ')}` : 'the hand is still'}
      </p>
    </section>
  );
}

function Record({ store, go }: { store: Store; go: (v: ViewId) => void }) {
  const [name, setName] = useState(`demo-${new Date().toISOString().slice(5, 16).replace(/[-:T]/g, '')}`);
  const [seed, setSeed] = useState(0);
  const running = store.s.status?.job;
  // A recording started elsewhere (another page, before a reload) is still this page's to stop.
  const guided =
    store.followed('guided') ?? (running?.kind === 'guided_demonstration' ? (store.s.jobs[running.id] ?? running) : null);
  const scripted = store.followed('scripted');
  const recording = guided && (guided.state === 'running' || guided.state === 'finishing');
  const valid = /^[A-Za-z0-9_-]{1,64}$/.test(name);
  const lastDemo = (j: typeof guided) => (j?.state === 'succeeded' ? j.result?.demonstration : null);
  // The newest of the two that ended.
  const done = [lastDemo(scripted), lastDemo(guided)].filter(Boolean).sort((a, b) => b.id - a.id)[0];
  return (
    <section class="panel" aria-labelledby="rec-h">
      <h2 id="rec-h">Demonstrate</h2>
      <div class="row">
        <label>
          Name
          <input value={name} onInput={(e) => setName((e.target as HTMLInputElement).value)} aria-invalid={!valid} />
        </label>
        {!valid && <span class="error-text">letters, digits, - and _ only (1–64)</span>}
        {!recording ? (
          <button
            class="primary"
            disabled={!valid}
            onClick={() =>
              void store.startJob('guided', `record '${name}' by guiding`, '/api/v1/demonstrations/guided', { name })
            }
          >
            ● Record by guiding
          </button>
        ) : (
          <button
            class="primary"
            onClick={() =>
              void store.act('stop recording', () => store.api.post('/api/v1/demonstrations/guided/finish'))
            }
          >
            ■ Stop recording
          </button>
        )}
      </div>
      <div class="row">
        <label>
          Seed
          <input type="number" min={0} value={seed} onInput={(e) => setSeed(Number((e.target as HTMLInputElement).value))} />
        </label>
        <button
          disabled={!valid || !!recording}
          onClick={() =>
            void store.startJob('scripted', `run the scripted demonstration '${name}'`, '/api/v1/demonstrations', {
              name,
              seed,
            })
          }
        >
          Run the scripted demonstrator
        </button>
      </div>
      {guided && (
        <>
          <JobLine job={guided} what="Guided recording" />
          {recording && <p class="muted">Recording {guided.done} s — guide the hand, then stop.</p>}
        </>
      )}
      {scripted && (
        <>
          <JobLine job={scripted} what="Scripted demonstration" />
          {scripted.state === 'running' && <Progress done={scripted.done} total={scripted.total} label="Scripted demonstration" />}
        </>
      )}
      {done && (
        <p>
          Recorded demonstration {done.id} ({done.style}
          {done.problem ? `; ${done.problem}` : ''}).{' '}
          <button onClick={() => { store.set({ demo: done.id }); go('segments'); }}>Review its segments →</button>
        </p>
      )}
    </section>
  );
}

export function TeachView({ store, go }: { store: Store; go: (v: ViewId) => void }) {
  useStore(store);
  return (
    <div class="view teach-view">
      <h2 class="view-title">Teach</h2>
      <div class="cols">
        <div>
          <Record store={store} go={go} />
          <Guide store={store} />
        </div>
        <div>
          <Cameras store={store} small />
          <ForceGauge store={store} />
        </div>
      </div>
    </div>
  );
}
