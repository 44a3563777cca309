// Plot decimation and the live telemetry buffer: what keeps the plots cheap at 60 Hz.

/** Columns as uPlot takes them: x first, then one array per series. */
export type Columns = number[][];

/**
 * Min–max decimation into `buckets` buckets of x: each keeps its first x with the smallest
 * and the largest y of every series (in time order), so no peak a technician looks for is
 * lost. Series shorter than x are read as missing (NaN). Under 2·buckets points: unchanged.
 */
export function minMaxDecimate(cols: Columns, buckets: number): Columns {
  const [xs, ...ys] = cols;
  const n = xs.length;
  if (buckets < 1 || n <= 2 * buckets) return cols.map((c) => c.slice());
  const out: Columns = cols.map(() => []);
  const per = n / buckets;
  for (let b = 0; b < buckets; b++) {
    const lo = Math.floor(b * per);
    const hi = Math.min(n, Math.floor((b + 1) * per));
    if (hi <= lo) continue;
    // The indices of the extremes of every series in this bucket, in time order.
    const picks = new Set<number>();
    for (const y of ys) {
      let iMin = -1;
      let iMax = -1;
      for (let i = lo; i < hi; i++) {
        const v = y[i];
        if (v === undefined || Number.isNaN(v)) continue;
        if (iMin < 0 || v < y[iMin]) iMin = i;
        if (iMax < 0 || v > y[iMax]) iMax = i;
      }
      if (iMin >= 0) {
        picks.add(iMin);
        picks.add(iMax);
      }
    }
    if (picks.size === 0) picks.add(lo);
    for (const i of [...picks].sort((a, b2) => a - b2)) {
      out[0].push(xs[i]);
      ys.forEach((y, k) => out[k + 1].push(y[i] ?? NaN));
    }
  }
  return out;
}

/** A fixed-size ring of samples with `width` channels and a time: the live plots' memory. */
export class Ring {
  private t: Float64Array;
  private ch: Float64Array[];
  private head = 0;
  private count = 0;

  constructor(
    readonly capacity: number,
    readonly width: number,
  ) {
    this.t = new Float64Array(capacity);
    this.ch = Array.from({ length: width }, () => new Float64Array(capacity));
  }

  get length(): number {
    return this.count;
  }

  /** Adds a sample; a time older than the last one clears the ring (the cell was reloaded). */
  push(time: number, values: ArrayLike<number>): void {
    if (this.count > 0 && time < this.t[(this.head - 1 + this.capacity) % this.capacity]) {
      this.clear();
    }
    this.t[this.head] = time;
    for (let k = 0; k < this.width; k++) this.ch[k][this.head] = values[k] ?? NaN;
    this.head = (this.head + 1) % this.capacity;
    this.count = Math.min(this.count + 1, this.capacity);
  }

  clear(): void {
    this.head = 0;
    this.count = 0;
  }

  /** The samples oldest first, as columns (time, then each channel). */
  columns(): Columns {
    const start = (this.head - this.count + this.capacity) % this.capacity;
    const read = (a: Float64Array) => {
      const out = new Array<number>(this.count);
      for (let i = 0; i < this.count; i++) out[i] = a[(start + i) % this.capacity];
      return out;
    };
    return [read(this.t), ...this.ch.map(read)];
  }

  /** The samples of the last `secs` seconds as columns. */
  window(secs: number): Columns {
    const cols = this.columns();
    const t = cols[0];
    if (t.length === 0) return cols;
    const from = t[t.length - 1] - secs;
    let i = 0;
    while (i < t.length && t[i] < from) i++;
    return cols.map((c) => c.slice(i));
  }
}
