// Augmentation: the robot probes its surroundings from the approved segmentation; a progress
// bar and a live log of each probe and its verdict.
import { useState } from 'preact/hooks';
import type { ViewId } from '../main';
import { useStore } from '../hooks';
import type { Store } from '../store';
import { Cameras, ForceGauge } from './scene';
import { JobLine, Progress } from './shell';

const vec = (d: number[]) => `[${d.map((x) => x.toFixed(2)).join(' ')}]`;

export function AugmentView({ store, go }: { store: Store; go: (v: ViewId) => void }) {
  useStore(store);
  const demos = store.s.demonstrations;
  const [demoId, setDemoId] = useState<number | null>(null);
  const id = demoId ?? store.s.demo ?? demos.at(-1)?.id ?? null;
  const job = store.followed('augment');
  const log = job?.log ?? [];
  const running = job && (job.state === 'running' || job.state === 'finishing');
  const policy = job?.state === 'succeeded' ? job.result?.policy : null;
  return (
    <div class="view augment-view">
      <h2 class="view-title">Augment</h2>
      <div class="cols">
        <section class="panel" aria-labelledby="aug-h">
          <h2 id="aug-h">Let the robot probe</h2>
          <p class="muted">
            From the approved segmentation the robot replays the demonstration and, in every contact
            phase, probes which directions are blocked: the constraint each node models and the
            event that ends it.
          </p>
          <div class="row">
            <label>
              Demonstration
              <select value={id ?? ''} onChange={(e) => setDemoId(Number((e.target as HTMLSelectElement).value))}>
                {demos.map((d) => (
                  <option key={d.id} value={d.id}>
                    {d.id} · {d.recording} · {d.variant}
                  </option>
                ))}
              </select>
            </label>
            <button
              class="primary"
              disabled={id === null || !!running}
              onClick={() =>
                void store.startJob('augment', `augment from demonstration ${id}`, `/api/v1/demonstrations/${id}/augment`, {})
              }
            >
              Start augmentation
            </button>
            {running && (
              <button onClick={() => void store.act('stop augmentation', () => store.api.post(`/api/v1/jobs/${job!.id}/cancel`))}>
                Stop
              </button>
            )}
          </div>
          <JobLine job={job} what="Augmentation" />
          {job && <Progress done={job.done} total={job.total} label="Augmentation progress" />}
          {policy && (
            <p>
              Stored policy <strong>{policy.name ?? ''} version {policy.version}</strong> (id {policy.id}).{' '}
              <button onClick={() => go('policy')}>See its graph →</button>
            </p>
          )}
          <h3>Probes</h3>
          {log.length === 0 ? (
            <p class="muted">{running ? 'replaying to the first contact…' : 'no probes yet'}</p>
          ) : (
            <div class="table-wrap" tabIndex={0} aria-label="Probe log">
              <table class="log">
                <thead>
                  <tr>
                    <th scope="col">#</th>
                    <th scope="col">node</th>
                    <th scope="col">action</th>
                    <th scope="col">direction</th>
                    <th scope="col">moved</th>
                    <th scope="col">pushed back</th>
                    <th scope="col">verdict</th>
                  </tr>
                </thead>
                <tbody>
                  {log.map((e, i) => (
                    <tr key={i} class={e.blocked ? 'blocked' : 'free'}>
                      <td>{i + 1 + (job?.log_dropped ?? 0)}</td>
                      <td>{e.node}</td>
                      <td>{e.action}</td>
                      <td>{vec(e.direction ?? [])}</td>
                      <td>
                        {(e.moved * 1000).toFixed(1)} of {(e.commanded * 1000).toFixed(0)} mm
                      </td>
                      <td>{Number(e.resisting_n ?? 0).toFixed(1)} N</td>
                      <td>
                        <strong>{e.blocked ? 'blocked' : 'free'}</strong>
                        {e.decision && !['blocked', 'free'].includes(e.decision) ? ` — ${e.decision}` : ''}
                      </td>
                    </tr>
                  ))}
                </tbody>
              </table>
            </div>
          )}
        </section>
        <div>
          <Cameras store={store} small />
          <ForceGauge store={store} />
        </div>
      </div>
    </div>
  );
}
