// The correction prompt: when the executor stops and asks, it says in plain words what was
// expected and what happened, with the snapshot at that moment, and offers to record the
// correction by guiding; once recorded, to accept it into the policy (a new version, shown
// against the one that ran) or to record it again.
import { useEffect, useRef, useState } from 'preact/hooks';
import { promptWords, requestReason } from '../words';
import type { ViewId } from '../main';
import { useStore } from '../hooks';
import type { Job, Store } from '../store';

export function CorrectionPrompt({ store, go }: { store: Store; go: (v: ViewId) => void }) {
  useStore(store);
  const p = store.s.prompt!;
  const c = p.correction;
  const w = promptWords(c);
  const reason = requestReason(c.message ?? '');
  // Recording while the followed correction job runs: the prompt docks so that the guiding keys
  // can be used, and it cannot be put away until the recording is finished.
  const running = store.s.status?.job;
  const job =
    store.followed('correction') ??
    (running?.kind === 'correction_recording' ? (store.s.jobs[running.id] ?? running) : null);
  const recording = !!job && (job.state === 'running' || job.state === 'finishing');
  const [finishing, setFinishing] = useState(false);
  const [accepting, setAccepting] = useState(false);
  const recorded = c.status === 'recorded' && !recording;
  const accept = async () => {
    setAccepting(true);
    const a = await store.acceptCorrection(c.id);
    setAccepting(false);
    if (a) go('policy');
  };
  const first = useRef<HTMLButtonElement>(null);
  useEffect(() => first.current?.focus(), [c.id]);
  useEffect(() => {
    const onKey = (e: KeyboardEvent) => {
      if (e.key === 'Escape' && !recording) store.closePrompt();
    };
    addEventListener('keydown', onKey);
    return () => removeEventListener('keydown', onKey);
  }, [recording]);
  const pos = (c.request?.position_m ?? []) as number[];
  const f = (c.request?.wrench_base ?? []) as number[];
  const start = async () => {
    const j = await store.startJob('correction', `record a correction for request ${c.id}`, `/api/v1/corrections/${c.id}/recording`, {});
    // The docked prompt says what to do now.
    void j;
  };
  // Finishing ends the recording job; its end (the recording closed and listed) says whether
  // the correction was kept — asked for until it comes, not left to the stream.
  const finish = async () => {
    const what = `finish the correction for request ${c.id}`;
    const r = await store.act(what, () => store.api.post<Job>(`/api/v1/corrections/${c.id}/recording/finish`));
    if (!r) return;
    setFinishing(true);
    const t0 = Date.now();
    for (;;) {
      const j = await store.act(what, () => store.api.get<Job>(`/api/v1/jobs/${r.id}`));
      if (!j) break;
      if (j.state === 'succeeded') {
        store.notice('ok', `The correction for request ${c.id} is recorded: accept it into the policy, or record it again.`);
        await store.refreshPrompt(c.id);
        break;
      }
      if (j.state === 'failed' || j.state === 'cancelled') {
        store.notice('error', `The correction recording ${j.state}${j.error ? `: ${j.error}` : ''}`, what);
        break;
      }
      if (Date.now() - t0 > 30000) {
        store.notice('error', 'The correction recording did not end within 30 s: see the jobs list.', what);
        break;
      }
      await new Promise((res) => setTimeout(res, 200));
    }
    setFinishing(false);
  };
  return (
    <div class={recording ? 'modal-back docked' : 'modal-back'}>
      <div class="modal" role="dialog" aria-labelledby="corr-h" aria-describedby="corr-d" data-correction={c.id}>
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
          {reason && <p class="muted">Why: {reason}</p>}
        </div>
        {p.snapshot ? (
          <img class="prompt-shot" src={p.snapshot} alt={`The cell when the robot asked: step ${c.node} stopped`} />
        ) : (
          <p class="muted">(no snapshot could be taken)</p>
        )}
        {recorded ? (
          <p class="explain">
            The correction is recorded (<code>{c.recording}</code>). Accept it to make a new version of the policy this run used: {c.request?.kind === 'free_space' ? 'the step replays your demonstration from where it failed' : 'a new step of the same kind takes over when this happens again, replaying your recovery'} — or record it again.
          </p>
        ) : (
          <p class="explain">Show the robot how to go on: guide it from here to where the step can resume. The recording is kept with this request.</p>
        )}
        {recording && <p class="docked-only">Recording the correction: guide the hand with the keys or the pad, then finish.</p>}
        <div class="row">
          {recorded ? (
            <>
              <button ref={first} class="primary" disabled={accepting} onClick={() => void accept()}>
                {accepting ? 'Folding it into the policy…' : 'Accept into the policy'}
              </button>
              <button onClick={() => void start()}>Record it again</button>
              <button onClick={() => store.closePrompt()}>Later</button>
            </>
          ) : !recording ? (
            <>
              <button ref={first} class="primary" onClick={() => void start()}>
                Record a correction by guiding
              </button>
              <button onClick={() => store.closePrompt()}>Later</button>
            </>
          ) : (
            <>
              <button class="primary" disabled={finishing} onClick={() => void finish()}>
                {finishing ? 'Finishing…' : 'Finish the correction'}
              </button>
              <button onClick={() => go('teach')}>Open the guiding keys</button>
            </>
          )}
        </div>
      </div>
    </div>
  );
}
