// The studio's stream (`/api/v1/stream`, a WebSocket) with reconnection: events carry a
// sequence number, and a client that lost the connection asks for what it missed
// (`?since=<last seq>`); telemetry is never replayed. The socket and the timer are injected so
// the logic is tested without a browser.

export type StreamState = 'connecting' | 'open' | 'lost' | 'reconnected' | 'closed';

export interface StreamMessage {
  v: number;
  seq?: number;
  type: string;
  [k: string]: unknown;
}

/** What the client needs of a WebSocket. */
export interface SocketLike {
  onopen: ((ev: unknown) => void) | null;
  onclose: ((ev: { code?: number; reason?: string }) => void) | null;
  onerror: ((ev: unknown) => void) | null;
  onmessage: ((ev: { data: unknown }) => void) | null;
  close(): void;
}

export interface StreamOptions {
  /** The URL to open, asking for the events after `since` (0: none yet). */
  url: (since: number) => string;
  open: (url: string) => SocketLike;
  onMessage: (m: StreamMessage) => void;
  onState?: (s: StreamState, detail: string) => void;
  /** Waits before reconnecting, ms, by attempt (default 250, 500, 1000, 2000, then 4000). */
  backoff?: (attempt: number) => number;
  setTimer?: (f: () => void, ms: number) => unknown;
  clearTimer?: (t: unknown) => void;
}

export const defaultBackoff = (attempt: number): number =>
  Math.min(4000, 250 * 2 ** Math.max(0, attempt));

export class StreamClient {
  private socket: SocketLike | null = null;
  private timer: unknown = null;
  private attempt = 0;
  private everOpened = false;
  private stopped = false;
  /** The last event sequence number handled (events at or below it are dropped). */
  lastSeq = 0;
  state: StreamState = 'connecting';
  /** Events the server no longer had when we reconnected (a gap), in total. */
  missed = 0;

  constructor(private o: StreamOptions) {}

  start(): void {
    this.stopped = false;
    this.connect();
  }

  stop(): void {
    this.stopped = true;
    if (this.timer !== null) (this.o.clearTimer ?? clearTimeout)(this.timer as never);
    this.timer = null;
    const s = this.socket;
    this.socket = null;
    s?.close();
    this.set('closed', 'stopped');
  }

  private set(s: StreamState, detail: string): void {
    this.state = s;
    this.o.onState?.(s, detail);
  }

  private connect(): void {
    const s = this.o.open(this.o.url(this.lastSeq));
    this.socket = s;
    s.onopen = () => {
      if (this.socket !== s) return;
      const again = this.everOpened;
      this.everOpened = true;
      this.attempt = 0;
      this.set(
        again ? 'reconnected' : 'open',
        again ? `reconnected: caught up from event ${this.lastSeq}` : 'connected',
      );
    };
    s.onmessage = (ev) => {
      if (this.socket !== s || typeof ev.data !== 'string') return;
      let m: StreamMessage;
      try {
        m = JSON.parse(ev.data) as StreamMessage;
      } catch {
        return;
      }
      if (m.type === 'gap') {
        const oldest = Number(m.oldest_kept ?? 0);
        this.missed += Math.max(0, oldest - 1 - this.lastSeq);
      }
      if (typeof m.seq === 'number') {
        if (m.seq <= this.lastSeq) return;
        this.lastSeq = m.seq;
      }
      this.o.onMessage(m);
    };
    s.onerror = () => {};
    s.onclose = (ev) => {
      if (this.socket !== s) return;
      this.socket = null;
      if (this.stopped) return;
      const why = ev?.reason ? `: ${ev.reason}` : '';
      const wait = (this.o.backoff ?? defaultBackoff)(this.attempt++);
      this.set('lost', `connection lost${why}; reconnecting in ${(wait / 1000).toFixed(1)} s`);
      this.timer = (this.o.setTimer ?? setTimeout)(() => {
        this.timer = null;
        if (!this.stopped) {
          this.set('connecting', 'reconnecting');
          this.connect();
        }
      }, wait);
    };
  }
}
