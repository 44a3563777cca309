import { describe, expect, it } from 'vitest';
import { minMaxDecimate, Ring } from '../src/decimate';

describe('min-max decimation', () => {
  it('keeps every peak and the time order, in at most two points a bucket per series', () => {
    const n = 10_000;
    const xs = Array.from({ length: n }, (_, i) => i / 1000);
    const ys = xs.map((x) => Math.sin(x * 7));
    ys[4321] = 50; // a spike a plot must not hide
    ys[8765] = -40;
    const [dx, dy] = minMaxDecimate([xs, ys], 200);
    expect(dx.length).toBeLessThanOrEqual(400);
    expect(dx.length).toBeGreaterThanOrEqual(200);
    expect(Math.max(...dy)).toBe(50);
    expect(Math.min(...dy)).toBe(-40);
    expect(dx[dy.indexOf(50)]).toBeCloseTo(4.321, 6);
    for (let i = 1; i < dx.length; i++) expect(dx[i]).toBeGreaterThan(dx[i - 1]);
  });

  it('leaves short series alone and skips missing values', () => {
    const cols = [
      [0, 1, 2],
      [1, NaN, 3],
    ];
    expect(minMaxDecimate(cols, 10)).toEqual(cols);
    const xs = Array.from({ length: 100 }, (_, i) => i);
    const ys = xs.map((i) => (i % 10 === 3 ? 5 : NaN));
    const [dx, dy] = minMaxDecimate([xs, ys], 10);
    expect(dy.every((v) => v === 5)).toBe(true);
    expect(dx).toEqual([3, 13, 23, 33, 43, 53, 63, 73, 83, 93]);
  });

  it('keeps the extremes of every series, not only the first', () => {
    const xs = Array.from({ length: 1000 }, (_, i) => i);
    const a = xs.map(() => 0);
    const b = xs.map(() => 0);
    b[555] = 9;
    const [, da, db] = minMaxDecimate([xs, a, b], 20);
    expect(Math.max(...db)).toBe(9);
    expect(da.length).toBe(db.length);
  });
});

describe('the telemetry ring', () => {
  it('keeps the newest samples oldest first and windows them by time', () => {
    const r = new Ring(5, 2);
    for (let i = 0; i < 8; i++) r.push(i * 0.1, [i, -i]);
    const [t, a, b] = r.columns();
    expect(r.length).toBe(5);
    expect(a).toEqual([3, 4, 5, 6, 7]);
    expect(b).toEqual([-3, -4, -5, -6, -7]);
    expect(t[0]).toBeCloseTo(0.3);
    const [tw, aw] = r.window(0.25);
    expect(aw).toEqual([5, 6, 7]);
    expect(tw.length).toBe(3);
  });

  it('starts afresh when time goes back (the cell was reloaded)', () => {
    const r = new Ring(10, 1);
    r.push(5, [1]);
    r.push(6, [2]);
    r.push(0.5, [3]);
    expect(r.columns()).toEqual([[0.5], [3]]);
  });
});
