// The page's state, filled from the API and the stream: one store, views subscribe to it.
// Telemetry (60 Hz) does not go through it: it lands in a ring the live views read once per
// animation frame, so a busy stream never re-renders the page.

import { Api, ApiError, refusalWords } from './api';
import { Ring } from './decimate';
import type { Policy } from './graph';
import { type StreamMessage, StreamClient, type StreamState } from './stream';

export interface Job {
  id: number;
  kind: string;
  state: 'running' | 'finishing' | 'succeeded' | 'failed' | 'cancelled';
  done: number;
  total: number;
  result?: Record<string, any> | null;
  error?: string | null;
  log?: Record<string, any>[];
  log_dropped?: number;
}

export interface Loaded {
  task: string;
  variant: string;
  seed: number;
  sensor: string;
  scene: string;
  profile?: string;
  wrench_limit_n?: number;
  force_bound_n?: number;
  hard_limit_n?: number;
}

export interface Status {
  time_secs: number;
  mode: string | null;
  stop_text: string | null;
  recording: string | null;
  task: Loaded | null;
  job: Job | null;
  ee_position_m: number[];
  wrench_ee: number[];
}

export interface Task {
  name: string;
  description: string;
  profile: string;
  demo_variant: string;
  variants: { name: string; description: string }[];
}

export interface Demonstration {
  id: number;
  recording: string;
  task: string;
  variant: string;
  seed: number;
  style: string;
  stages: Record<string, boolean>;
  problem: string | null;
  created_at: string;
}

export interface PolicyVersion {
  id: number;
  name: string;
  version: number;
  reason: string;
  author: string;
  parent_id?: number | null;
  created_at: string;
}

export interface Correction {
  id: number;
  execution_id: number;
  node: string;
  expected: string;
  observed: string;
  message: string;
  request: Record<string, any>;
  status: string;
  created_at: string;
  recording?: string | null;
  /** The policy version an accepted correction made. */
  policy_id?: number | null;
}

/** What accepting a correction made (`POST /api/v1/corrections/{id}/accept`). */
export interface Accepted {
  policy: { id: number; name: string; version: number; parent_id: number | null };
  correction: Correction;
  kind: 'replace' | 'recovery';
  node: string;
  edges_added: { from: string; to: string; on: string }[];
  summary: string;
  vision: string;
}

export interface Notice {
  id: number;
  kind: 'error' | 'info' | 'progress' | 'ok';
  text: string;
  /** What the user tried, when the notice answers an action. */
  what?: string;
  at: number;
}

export interface CellEvent {
  id: number;
  text: string;
  event: Record<string, any>;
}

export interface State {
  signedOut: boolean;
  stream: { state: StreamState; detail: string };
  status: Status | null;
  tasks: Task[];
  control: { holder: string | null; requested_by: string | null };
  jobs: Record<number, Job>;
  demonstrations: Demonstration[];
  policies: PolicyVersion[];
  policyGraphs: Record<number, Policy>;
  corrections: Correction[];
  /** Two versions the Policy view is asked to show the diff of (after a correction). */
  diffAsked: { from: number; to: number } | null;
  /** The correction request the prompt shows (null: none open). */
  prompt: { correction: Correction; snapshot: string | null; shownAt: number } | null;
  events: CellEvent[];
  notices: Notice[];
  /** The job each view follows (the latest of its kind started from this page). */
  follow: Record<string, number | undefined>;
  /** The demonstration being reviewed and augmented (null: the newest). */
  demo: number | null;
}

type Listener = () => void;

export const TELEMETRY_SECS = 30;

export class Store {
  readonly api: Api;
  readonly telemetry = new Ring(60 * TELEMETRY_SECS, 7); // fx fy fz tx ty tz gripper
  latest: { time: number; wrench: number[]; position: number[]; gripper: number; mode: string | null } | null = null;
  telemetryCount = 0;
  private listeners = new Set<Listener>();
  private noticeId = 0;
  private stream: StreamClient | null = null;
  readonly clientName: string;
  s: State = {
    signedOut: false,
    stream: { state: 'connecting', detail: 'connecting' },
    status: null,
    tasks: [],
    control: { holder: null, requested_by: null },
    jobs: {},
    demonstrations: [],
    policies: [],
    policyGraphs: {},
    corrections: [],
    diffAsked: null,
    prompt: null,
    events: [],
    notices: [],
    follow: {},
    demo: null,
  };

  constructor(api?: Api) {
    this.api =
      api ?? new Api('', undefined, typeof sessionStorage === 'undefined' ? null : sessionStorage);
    this.api.onSignedOut = () => this.set({ signedOut: true });
    this.clientName =
      this.api.control?.client ?? `technician-${Math.random().toString(36).slice(2, 6)}`;
  }

  subscribe(l: Listener): () => void {
    this.listeners.add(l);
    return () => this.listeners.delete(l);
  }

  set(patch: Partial<State>): void {
    this.s = { ...this.s, ...patch };
    for (const l of this.listeners) l();
  }

  /** Every error said on this page, oldest first (what automation reads back). */
  readonly errorLog: string[] = [];

  notice(kind: Notice['kind'], text: string, what?: string): number {
    const n: Notice = { id: ++this.noticeId, kind, text, what, at: Date.now() };
    if (kind === 'error') this.errorLog.push(what ? `${what}: ${text}` : text);
    // Six at most on screen; an error is never pushed out by newer news, only dismissed.
    const keep = this.s.notices.filter((x) => x.kind === 'error').slice(-5);
    const rest = this.s.notices.filter((x) => x.kind !== 'error').slice(-Math.max(0, 5 - keep.length));
    this.set({ notices: [...this.s.notices.filter((x) => keep.includes(x) || rest.includes(x)), n] });
    // Errors stay until dismissed; the rest fade after a while.
    if (kind !== 'error') setTimeout(() => this.dismiss(n.id), 8000);
    return n.id;
  }

  dismiss(id: number): void {
    this.set({ notices: this.s.notices.filter((n) => n.id !== id) });
  }

  /** Runs an action, showing its refusal in words beside what was tried; the value or null. */
  async act<T>(what: string, f: () => Promise<T>): Promise<T | null> {
    try {
      return await f();
    } catch (e) {
      if (e instanceof ApiError && e.status === 401) return null;
      this.notice('error', refusalWords(e), what);
      return null;
    }
  }

  get haveControl(): boolean {
    return !!this.api.control && this.s.control.holder === this.api.control.client;
  }

  async start(): Promise<void> {
    // The stream first: what happens while the lists load is not lost.
    this.openStream();
    await Promise.all([
      this.refreshStatus(),
      this.refreshTasks(),
      this.refreshControl(),
      this.refreshDemonstrations(),
      this.refreshPolicies(),
      this.refreshCorrections(),
      this.refreshJobs(),
    ]);
    if (this.s.signedOut) {
      this.stream?.stop();
      return;
    }
    setInterval(() => void this.refreshStatus(), 1000);
  }

  openStream(): void {
    const proto = location.protocol === 'https:' ? 'wss' : 'ws';
    this.stream = new StreamClient({
      url: (since) => `${proto}://${location.host}/api/v1/stream${since ? `?since=${since}` : ''}`,
      open: (u) => new WebSocket(u) as never,
      onMessage: (m) => this.onMessage(m),
      onState: (state, detail) => {
        this.set({ stream: { state, detail } });
        if (state === 'reconnected') {
          this.notice('info', `The live stream is back (${detail}).`);
          void this.refreshJobs();
        }
        if (state === 'lost') void this.checkSignedIn();
      },
    });
    this.stream.start();
  }

  private async checkSignedIn(): Promise<void> {
    try {
      await this.api.get('/api/v1/health');
    } catch {
      /* a 401 sets signedOut; anything else is the server being away */
    }
  }

  private onMessage(m: StreamMessage): void {
    switch (m.type) {
      case 'telemetry': {
        const w = (m.wrench_ee as number[]) ?? [];
        const g = Number(m.gripper_g ?? NaN);
        this.telemetry.push(Number(m.time_secs), [...w, g]);
        this.telemetryCount++;
        this.latest = {
          time: Number(m.time_secs),
          wrench: w,
          position: (m.ee_position_m as number[]) ?? [],
          gripper: g,
          mode: (m.mode as string) ?? null,
        };
        break;
      }
      case 'job': {
        const job = m.job as Job;
        this.set({ jobs: { ...this.s.jobs, [job.id]: job } });
        if (job.state === 'succeeded' || job.state === 'failed' || job.state === 'cancelled') this.onJobEnded(job);
        break;
      }
      case 'event': {
        const e = { id: Number(m.id), text: String(m.text), event: m.event as Record<string, any> };
        this.set({ events: [...this.s.events.slice(-199), e] });
        void this.refreshStatus();
        break;
      }
      case 'control':
        this.set({
          control: {
            holder: (m.holder as string) ?? null,
            requested_by: (m.requested_by as string) ?? null,
          },
        });
        break;
      case 'correction_request': {
        // A replayed request may have been answered since: ask for the list as it is now, and
        // prompt only if it is still open.
        const c = m.request as Correction;
        void this.refreshCorrections().then(() => {
          const now = this.s.corrections.find((x) => x.id === c.id);
          if (now?.status === 'open' && this.s.prompt?.correction.id !== c.id) void this.showPrompt(now);
        });
        break;
      }
      case 'policy':
        void this.refreshPolicies();
        break;
      case 'gap':
        this.notice(
          'info',
          'Some older events were no longer kept by the studio while this page was away: the lists were reloaded.',
        );
        void this.refreshAll();
        break;
      default:
        break;
    }
  }

  private onJobEnded(job: Job): void {
    if (job.kind === 'demonstration' || job.kind === 'guided_demonstration' || job.kind === 'guiding')
      void this.refreshDemonstrations();
    if (job.kind === 'augmentation') void this.refreshPolicies();
    if (job.kind === 'correction_recording' || job.kind === 'execution') void this.refreshCorrections();
  }

  async refreshAll(): Promise<void> {
    await Promise.all([
      this.refreshStatus(),
      this.refreshControl(),
      this.refreshDemonstrations(),
      this.refreshPolicies(),
      this.refreshCorrections(),
      this.refreshJobs(),
    ]);
  }

  private statusBusy = false;
  private statusAgain = false;

  /** Reloads the status; calls while one is in flight coalesce into one more (a replay of
   * thousands of events asks once, not thousands of times). */
  async refreshStatus(): Promise<void> {
    if (this.statusBusy) {
      this.statusAgain = true;
      return;
    }
    this.statusBusy = true;
    try {
      do {
        this.statusAgain = false;
        try {
          this.set({ status: await this.api.get<Status>('/api/v1/status') });
        } catch {
          /* shown by the stream state */
        }
      } while (this.statusAgain);
    } finally {
      this.statusBusy = false;
    }
  }
  async refreshTasks(): Promise<void> {
    await this.act('list the tasks', async () => {
      const t = await this.api.get<{ tasks: Task[]; errors: string[] }>('/api/v1/tasks');
      for (const e of t.errors) this.notice('error', `A task file could not be read: ${e}`);
      this.set({ tasks: t.tasks });
    });
  }
  async refreshControl(): Promise<void> {
    await this.act('see who has control', async () => {
      const c = await this.api.get<State['control']>('/api/v1/control');
      this.set({ control: { holder: c.holder ?? null, requested_by: c.requested_by ?? null } });
    });
  }
  async refreshDemonstrations(): Promise<void> {
    await this.act('list the demonstrations', async () =>
      this.set({ demonstrations: await this.api.get<Demonstration[]>('/api/v1/demonstrations') }),
    );
  }
  async refreshPolicies(): Promise<void> {
    await this.act('list the policies', async () =>
      this.set({ policies: await this.api.get<PolicyVersion[]>('/api/v1/policies') }),
    );
  }
  async refreshCorrections(): Promise<void> {
    await this.act('list the correction requests', async () =>
      this.set({ corrections: await this.api.get<Correction[]>('/api/v1/corrections') }),
    );
  }
  async refreshJobs(): Promise<void> {
    await this.act('list the jobs', async () => {
      const list = await this.api.get<Job[]>('/api/v1/jobs');
      const jobs: Record<number, Job> = {};
      for (const j of list) jobs[j.id] = j;
      this.set({ jobs });
    });
  }

  async policyGraph(id: number): Promise<Policy | null> {
    const have = this.s.policyGraphs[id];
    if (have) return have;
    const p = await this.act(`open policy version ${id}`, () => this.api.get<Policy>(`/api/v1/policies/${id}`));
    if (p) this.set({ policyGraphs: { ...this.s.policyGraphs, [id]: p } });
    return p;
  }

  /** Starts a job from this page and follows it under `key`. */
  async startJob(key: string, what: string, path: string, body: unknown): Promise<Job | null> {
    const job = await this.act(what, () => this.api.post<Job>(path, body));
    if (job) {
      // The stream may have told of the job (even of its end) before this answer came.
      const jobs = job.id in this.s.jobs ? this.s.jobs : { ...this.s.jobs, [job.id]: job };
      this.set({ jobs, follow: { ...this.s.follow, [key]: job.id } });
    }
    return job;
  }

  followed(key: string): Job | null {
    const id = this.s.follow[key];
    return id === undefined ? null : (this.s.jobs[id] ?? null);
  }

  async takeControl(): Promise<void> {
    await this.act('take control of the robot', async () => {
      const g = await this.api.post<{ client: string; control_token: string }>('/api/v1/control', {
        client: this.clientName,
      });
      this.api.setControl({ client: g.client, token: g.control_token });
      await this.refreshControl();
      this.notice('ok', 'You have control of the robot.');
    });
  }

  /** Asks the holder for control: the token given works once they hand over. */
  async askControl(): Promise<void> {
    await this.act('ask for control of the robot', async () => {
      const g = await this.api.post<{ client: string; control_token: string }>('/api/v1/control/request', {
        client: this.clientName,
      });
      this.api.setControl({ client: g.client, token: g.control_token });
      await this.refreshControl();
      this.notice('info', `Asked ${this.s.control.holder ?? 'the holder'} for control: it is yours once they hand it over.`);
    });
  }

  async handOver(): Promise<void> {
    const to = this.s.control.requested_by;
    const r = await this.act(`hand control over to ${to}`, () => this.api.post('/api/v1/control/hand-over'));
    if (r !== null) {
      this.api.setControl(null);
      this.notice('ok', `${to} has control now.`);
    }
    await this.refreshControl();
  }

  async declineControl(): Promise<void> {
    await this.act('decline the request for control', () => this.api.post('/api/v1/control/decline'));
    await this.refreshControl();
  }

  async releaseControl(): Promise<void> {
    await this.act('release control', async () => {
      await this.api.post('/api/v1/control/release');
      this.api.setControl(null);
      await this.refreshControl();
    });
  }

  /** Called when the e-stop is pressed here (the guiding keys forget what is held). */
  readonly onEstop = new Set<() => void>();

  async estop(): Promise<void> {
    for (const f of this.onEstop) f();
    const r = await this.act('stop the robot (e-stop)', () => this.api.post('/api/v1/cell/estop'));
    if (r !== null) this.notice('error', 'E-STOP: the robot holds where it is until you recover it.');
    else this.notice('error', 'THE E-STOP WAS NOT CONFIRMED by the studio: use the cell’s hardware stop.');
    void this.refreshStatus();
  }

  async recover(): Promise<void> {
    const ok = await this.act('recover from the stop', () => this.api.post('/api/v1/cell/recover'));
    if (ok !== null) this.notice('ok', 'Recovered: the robot holds where it is and takes commands.');
    void this.refreshStatus();
  }

  async snapshotUrl(camera: string, w = 640, h = 480): Promise<string | null> {
    try {
      const r = await fetch(`/api/v1/cell/snapshot?camera=${camera}&width=${w}&height=${h}`, {
        credentials: 'same-origin',
      });
      if (r.status === 401) {
        this.set({ signedOut: true });
        return null;
      }
      if (!r.ok) return null;
      return URL.createObjectURL(await r.blob());
    } catch {
      return null;
    }
  }

  async showPrompt(c: Correction): Promise<void> {
    if (c.status !== 'open' && c.status !== 'recorded') return;
    const snapshot = await this.snapshotUrl('scene');
    this.closePrompt();
    this.set({ prompt: { correction: c, snapshot, shownAt: Date.now() } });
  }

  /** The prompt's request as the studio lists it now (after its recording ended). */
  async refreshPrompt(id: number): Promise<void> {
    await this.refreshCorrections();
    const now = this.s.corrections.find((x) => x.id === id);
    if (now && this.s.prompt?.correction.id === id) this.set({ prompt: { ...this.s.prompt, correction: now } });
  }

  /** Accepts request `id`'s recorded correction into a new policy version; the Policy view is
   * asked to show how it differs from the version the run used. */
  async acceptCorrection(id: number): Promise<Accepted | null> {
    const what = `accept the correction for request ${id}`;
    const a = await this.act(what, () => this.api.post<Accepted>(`/api/v1/corrections/${id}/accept`, {}));
    if (!a) return null;
    this.notice('ok', `Version ${a.policy.version} of '${a.policy.name}' made: ${a.summary}. ${a.vision}.`);
    await Promise.all([this.refreshCorrections(), this.refreshPolicies()]);
    if (a.policy.parent_id !== null) this.set({ diffAsked: { from: a.policy.parent_id, to: a.policy.id } });
    this.closePrompt();
    return a;
  }

  closePrompt(): void {
    const url = this.s.prompt?.snapshot;
    if (url) URL.revokeObjectURL(url);
    this.set({ prompt: null });
  }
}
