// The correction prompt: when the executor stops and asks, it says in plain words what was
// expected and what happened, with the snapshot at that moment, and offers to record the
// correction by guiding (the recording is kept with the request; folding it into the policy
// comes with the corrections work).
import { useEffect, useRef, useState } from 'preact/hooks';
import { EC_NAMES, eventWords } from '../graph';
import type { ViewId } from '../main';
import { useStore } from '../hooks';
import type { Store } from '../store';

const EXPECTED: Record<string, string> = {
  making_contact: 'a new contact',
  breaking_contact: 'the contact to break',
  gripper_close: 'the gripper to close',
  gripper_open: 'the gripper to open',
  done: 'the step to finish',
};
const OBSERVED: Record<string, string> = {
  making_contact: 'a new contact',
  breaking_contact: 'the contact breaking',
  gripper_close: 'the gripper closing',
  gripper_open: 'the gripper opening',
  done: 'the step finishing',
  timeout: 'nothing happening in the time allowed',
};
const snake = (e: string) => e.replace(/([a-z])([A-Z])/g, '$1_$2').toLowerCase();

/** The request in plain words: what the robot was doing, expected, and saw instead. */
export function promptWords(c: { node: string; expected: string; observed: string; request: Record<string, any> }) {
  const kind = EC_NAMES[c.request?.kind] ?? c.request?.kind ?? 'a';
  const obs = c.request?.observed;
  const o = obs?.kind === 'event' ? snake(String(obs.event)) : obs?.kind ? snake(String(obs.kind)) : snake(c.observed);
  const e = snake(String(c.request?.expected ?? c.expected));
  return {
    doing: `It was running step ${c.node} (a ${kind} primitive).`,
    expected: `It expected ${EXPECTED[e] ?? eventWords(e)}.`,
    observed: `Instead it observed ${OBSERVED[o] ?? eventWords(o)}.`,
  };
}

export function CorrectionPrompt({ store, go }: { store: Store; go: (v: ViewId) => void }) {
  useStore(store);
  const p = store.s.prompt!;
  const c = p.correction;
  const w = promptWords(c);
  const [recording, setRecording] = useState(false);
  const first = useRef<HTMLButtonElement>(null);
  useEffect(() => first.current?.focus(), [c.id]);
  const close = () => store.set({ prompt: null });
  const pos = (c.request?.position_m ?? []) as number[];
  const f = (c.request?.wrench_base ?? []) as number[];
  const start = async () => {
    const j = await store.startJob('correction', `record a correction for request ${c.id}`, `/api/v1/corrections/${c.id}/recording`, {});
    if (j) {
      setRecording(true);
      store.notice('info', 'Recording the correction: guide the hand with the keys or the pad in Teach, then finish it here.');
    }
  };
  const finish = async () => {
    const r = await store.act('finish the correction recording', () => store.api.post(`/api/v1/corrections/${c.id}/recording/finish`));
    if (r) {
      setRecording(false);
      store.notice('ok', `The correction for request ${c.id} is recorded and kept with it.`);
      void store.refreshCorrections();
      close();
    }
  };
  return (
    <div class={recording ? 'modal-back docked' : 'modal-back'}>
      <div class="modal" role="dialog" aria-modal={!recording} aria-labelledby="corr-h" aria-describedby="corr-d" data-correction={c.id}>
        <h2 id="corr-h">The robot needs your help</h2>
        <div id="corr-d">
          <p>
            <strong>{w.doing}</strong> {w.expected} <strong>{w.observed}</strong> It stopped and holds where it is, in a safe
            hold.
          </p>
          <p class="muted">
            Expected: <code>{c.expected}</code> · observed: <code>{c.observed}</code> · execution {c.execution_id} · request {c.id}
            {pos.length === 3 && ` · hand at (${pos.map((x) => (x * 100).toFixed(1)).join(', ')}) cm`}
            {f.length >= 3 && ` · force ${Math.hypot(f[0], f[1], f[2]).toFixed(1)} N`}
          </p>
        </div>
        {p.snapshot ? (
          <img class="prompt-shot" src={p.snapshot} alt={`The cell when the robot asked: step ${c.node} stopped`} />
        ) : (
          <p class="muted">(no snapshot could be taken)</p>
        )}
        <p>Show the robot how to go on: guide it from here to where the step can resume. The recording is kept with this request.</p>
        <div class="row">
          {!recording ? (
            <button ref={first} class="primary" onClick={() => void start()}>
              Record a correction by guiding
            </button>
          ) : (
            <>
              <button class="primary" onClick={() => void finish()}>
                Finish the correction
              </button>
              <button onClick={() => { go('teach'); }}>Open the guiding keys</button>
            </>
          )}
          <button onClick={close}>Later</button>
        </div>
      </div>
    </div>
  );
}
