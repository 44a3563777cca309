// What every view has around it: the header with the e-stop, who holds control, the stream's
// state; the notices (errors and progress in words); the sign-in message.
import type { Store } from '../store';

export function Header({ store }: { store: Store }) {
  const s = store.s;
  const st = s.status;
  const stopped = st?.mode === 'stopped';
  const mine = store.haveControl;
  const holder = s.control.holder;
  const openRequests = s.corrections.filter((c) => c.status === 'open');
  const toAccept = s.corrections.filter((c) => c.status === 'recorded');
  const streamText: Record<string, string> = {
    connecting: 'connecting…',
    open: 'live',
    reconnected: 'live',
    lost: 'stream lost — reconnecting',
    closed: 'stream closed',
  };
  return (
    <header class="top">
      <h1>EC Studio</h1>
      <div class="loaded" aria-label="Loaded task">
        {st?.task ? (
          <>
            <strong>{st.task.task.replace(/_/g, ' ')}</strong> · {st.task.variant} · seed {st.task.seed}
          </>
        ) : (
          'no task loaded'
        )}
      </div>
      <div class={`pill stream-${s.stream.state}`} role="status" aria-live="polite" title={s.stream.detail}>
        {streamText[s.stream.state] ?? s.stream.state}
      </div>
      <div class="mode" role="status" aria-live="polite">
        robot: <strong>{st?.mode ?? '…'}</strong>
        {stopped && st?.stop_text ? <span class="stop-why"> — {st.stop_text}</span> : null}
      </div>
      <div class="control" aria-label="Control of the robot">
        {mine ? (
          <>
            <span class="pill ok">you have control</span>
            {s.control.requested_by ? (
              <>
                <span class="pill ask" role="alert">
                  {s.control.requested_by} asks for control
                </span>
                <button onClick={() => void store.handOver()}>Hand over</button>
                <button onClick={() => void store.declineControl()}>Decline</button>
              </>
            ) : (
              <button onClick={() => void store.releaseControl()}>Release</button>
            )}
          </>
        ) : (
          <>
            <span class="pill">{holder ? `${holder} has control` : 'nobody has control'}</span>
            {!holder ? (
              <button onClick={() => void store.takeControl()}>Take control</button>
            ) : s.control.requested_by === store.clientName ? (
              <span class="pill">asked — waiting for {holder}</span>
            ) : (
              <>
                <button onClick={() => void store.takeControl()}>Take control</button>
                <button onClick={() => void store.askControl()}>Ask for control</button>
              </>
            )}
          </>
        )}
      </div>
      {openRequests.length > 0 && !s.prompt && (
        <button class="requests" onClick={() => void store.showPrompt(openRequests.at(-1)!)}>
          {openRequests.length === 1 ? '1 correction request' : `${openRequests.length} correction requests`} open
        </button>
      )}
      {toAccept.length > 0 && openRequests.length === 0 && !s.prompt && (
        <button class="requests" onClick={() => void store.showPrompt(toAccept.at(-1)!)}>
          {toAccept.length === 1 ? '1 correction' : `${toAccept.length} corrections`} to accept
        </button>
      )}
      {stopped && (
        <button class="recover" onClick={() => void store.recover()}>
          Recover
        </button>
      )}
      <button class="estop" onClick={() => void store.estop()} aria-keyshortcuts="Space" title="Emergency stop (Space)">
        E-STOP
      </button>
    </header>
  );
}

export function Notices({ store }: { store: Store }) {
  const list = store.s.notices;
  return (
    <section class="notices" aria-label="Messages">
      {list.map((n) => (
        // Each announces itself once: errors at once (alert), the rest politely (status).
        <div key={n.id} class={`notice ${n.kind}`} role={n.kind === 'error' ? 'alert' : 'status'}>
          {n.what && <div class="what">{n.kind === 'error' ? 'Tried to ' : ''}{n.what}</div>}
          <div>{n.text}</div>
          <button class="dismiss" aria-label="Dismiss this message" onClick={() => store.dismiss(n.id)}>
            ×
          </button>
        </div>
      ))}
    </section>
  );
}

export function SignIn() {
  return (
    <main class="signin">
      <h1>EC Studio</h1>
      <h2>Sign in</h2>
      <p>
        This page's token is not (or no longer) valid: the studio was restarted, or the link was not
        the one it printed. Open the URL that <code>studio serve</code> printed when it started (it
        ends in <code>/?token=…</code>), or paste its token here.
      </p>
      <form method="get" action="/">
        <label>
          Token <input name="token" autocomplete="off" size={34} />
        </label>{' '}
        <button type="submit">Sign in</button>
      </form>
    </main>
  );
}

/** A progress bar with its words. */
export function Progress({ done, total, label }: { done: number; total: number; label: string }) {
  const pct = total > 0 ? Math.round((100 * done) / total) : null;
  return (
    <div class="progress">
      <div
        class="bar"
        role="progressbar"
        aria-label={label}
        aria-valuemin={0}
        aria-valuemax={total || undefined}
        aria-valuenow={total ? done : undefined}
      >
        <div class="fill" style={{ width: pct === null ? '30%' : `${pct}%` }} data-indeterminate={pct === null} />
      </div>
      <span>{pct === null ? 'working…' : `${done} of ${total} (${pct} %)`}</span>
    </div>
  );
}

export function JobLine({ job, what }: { job: { state: string; error?: string | null } | null; what: string }) {
  if (!job) return null;
  const words: Record<string, string> = {
    running: 'running',
    finishing: 'finishing (stopping the recording, judging, storing)',
    succeeded: 'done',
    failed: 'failed',
    cancelled: 'stopped',
  };
  return (
    <p class={`jobline ${job.state}`} role="status">
      {what}: <strong>{words[job.state] ?? job.state}</strong>
      {job.error ? ` — ${job.error}` : ''}
    </p>
  );
}

/** How far to move the board: x and y in centimetres, yaw in degrees. */
export interface Shift {
  x: number;
  y: number;
  yaw: number;
}

/** The three fields of a board shift (the Scene's "move" and the Run's "move the board"). */
export function ShiftInputs({ shift, onChange }: { shift: Shift; onChange: (s: Shift) => void }) {
  const field = (k: keyof Shift, label: string, step: number) => (
    <label>
      {label}
      <input
        type="number"
        step={step}
        value={shift[k]}
        onInput={(e) => onChange({ ...shift, [k]: Number((e.target as HTMLInputElement).value) })}
      />
    </label>
  );
  return (
    <>
      {field('x', 'x, cm', 0.5)}
      {field('y', 'y, cm', 0.5)}
      {field('yaw', 'yaw, °', 1)}
    </>
  );
}
