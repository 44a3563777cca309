import { describe, expect, it } from 'vitest';
import { type SocketLike, StreamClient, type StreamMessage, type StreamState } from '../src/stream';

class FakeSocket implements SocketLike {
  onopen: ((ev: unknown) => void) | null = null;
  onclose: ((ev: { code?: number; reason?: string }) => void) | null = null;
  onerror: ((ev: unknown) => void) | null = null;
  onmessage: ((ev: { data: unknown }) => void) | null = null;
  closed = false;
  constructor(readonly url: string) {}
  close() {
    this.closed = true;
  }
  send(m: object) {
    this.onmessage?.({ data: JSON.stringify({ v: 1, ...m }) });
  }
  drop(reason = '') {
    this.onclose?.({ code: 1006, reason });
  }
}

function rig() {
  const sockets: FakeSocket[] = [];
  const got: StreamMessage[] = [];
  const states: [StreamState, string][] = [];
  const timers: { f: () => void; ms: number }[] = [];
  const c = new StreamClient({
    url: (since) => `ws://studio/api/v1/stream${since ? `?since=${since}` : ''}`,
    open: (u) => {
      const s = new FakeSocket(u);
      sockets.push(s);
      return s;
    },
    onMessage: (m) => got.push(m),
    onState: (s, d) => states.push([s, d]),
    setTimer: (f, ms) => timers.push({ f, ms }),
    clearTimer: () => {},
  });
  return { c, sockets, got, states, timers };
}

describe('the stream client', () => {
  it('reconnects after a loss asking for the events it missed, and says so', () => {
    const { c, sockets, got, states, timers } = rig();
    c.start();
    sockets[0].onopen?.({});
    sockets[0].send({ seq: 1, type: 'event' });
    sockets[0].send({ type: 'telemetry' });
    sockets[0].send({ seq: 2, type: 'job' });
    sockets[0].drop('too far behind');
    expect(states.at(-1)?.[0]).toBe('lost');
    expect(states.at(-1)?.[1]).toContain('too far behind');
    expect(timers).toHaveLength(1);
    timers[0].f();
    expect(sockets[1].url).toBe('ws://studio/api/v1/stream?since=2');
    sockets[1].onopen?.({});
    expect(states.at(-1)).toEqual(['reconnected', 'reconnected: caught up from event 2']);
    // The server replays from 3; an event seen before is not handled twice.
    sockets[1].send({ seq: 2, type: 'job' });
    sockets[1].send({ seq: 3, type: 'correction_request' });
    expect(got.map((m) => m.seq ?? 't')).toEqual([1, 't', 2, 3]);
  });

  it('backs off while the server is away and resets once it answers', () => {
    const { c, sockets, timers } = rig();
    c.start();
    for (let i = 0; i < 6; i++) {
      sockets[i].drop();
      timers[i].f();
    }
    expect(timers.map((t) => t.ms)).toEqual([250, 500, 1000, 2000, 4000, 4000]);
    sockets[6].onopen?.({});
    sockets[6].drop();
    expect(timers[6].ms).toBe(250);
  });

  it('counts what a gap lost and stops for good when stopped', () => {
    const { c, sockets, timers, states } = rig();
    c.start();
    sockets[0].onopen?.({});
    sockets[0].send({ seq: 5, type: 'event' });
    sockets[0].send({ seq: 100, type: 'gap', oldest_kept: 50 });
    expect(c.missed).toBe(44);
    c.stop();
    expect(sockets[0].closed).toBe(true);
    sockets[0].drop();
    expect(timers).toHaveLength(0);
    expect(states.at(-1)?.[0]).toBe('closed');
  });

  it('ignores a socket it has replaced and bad JSON', () => {
    const { c, sockets, got, timers } = rig();
    c.start();
    sockets[0].drop();
    timers[0].f();
    sockets[0].onmessage?.({ data: JSON.stringify({ v: 1, seq: 9, type: 'event' }) });
    sockets[1].onmessage?.({ data: '{not json' });
    expect(got).toHaveLength(0);
  });
});
