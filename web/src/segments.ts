// The segment review's logic: boundaries between segments, which one the pointer is on, the
// edits the API takes (move a boundary, merge, split, relabel), and their words.

export interface Segment {
  start: number;
  end: number;
  start_secs: number;
  end_secs: number;
  label: 'free_space' | 'in_contact';
  mean_force_n?: number;
  displacement_m?: number;
  rotation_rad?: number;
}

export interface Candidate {
  index: number;
  time_secs: number;
  source: 'gripper' | 'force_rising' | 'force_falling' | 'zvc' | 'edited' | string;
  survived: boolean;
}

export type SegmentEdit =
  | { edit: 'move_boundary'; after: number; to_secs: number }
  | { edit: 'merge'; first: number }
  | { edit: 'split'; segment: number; at_secs: number }
  | { edit: 'relabel'; segment: number; label: Segment['label'] };

/** Candidate boundaries' colours by source (Fig. 3). */
export const SOURCE_COLORS: Record<string, string> = {
  gripper: '#1b7f3a',
  force_rising: '#c0392b',
  force_falling: '#e67e22',
  zvc: '#2c6fbb',
  edited: '#3a3f47',
};

export const SOURCE_NAMES: Record<string, string> = {
  gripper: 'gripper action',
  force_rising: 'force edge (rising)',
  force_falling: 'force edge (falling)',
  zvc: 'zero-velocity crossing',
  edited: 'your edit',
};

/** The boundary after each segment but the last: the time between it and the next one. */
export function boundaries(segs: Segment[]): { after: number; secs: number }[] {
  const out: { after: number; secs: number }[] = [];
  for (let i = 0; i + 1 < segs.length; i++) out.push({ after: i, secs: segs[i + 1].start_secs });
  return out;
}

/** The segment that holds time `t`, or -1. */
export function segmentAt(segs: Segment[], t: number): number {
  for (let i = 0; i < segs.length; i++) {
    const last = i === segs.length - 1;
    if (t >= segs[i].start_secs && (t < segs[i + 1]?.start_secs || (last && t <= segs[i].end_secs)))
      return i;
  }
  return -1;
}

/** The boundary within `tolSecs` of `t` (the nearest), or null: what a drag picks up. */
export function boundaryNear(segs: Segment[], t: number, tolSecs: number): number | null {
  let best: number | null = null;
  let bestD = tolSecs;
  for (const b of boundaries(segs)) {
    const d = Math.abs(b.secs - t);
    if (d <= bestD) {
      best = b.after;
      bestD = d;
    }
  }
  return best;
}

/**
 * The edit a drag makes: a boundary moved from where it was to where it was let go. A drag
 * shorter than `minSecs` is a click, not an edit (null).
 */
export function dragEdit(segs: Segment[], after: number, toSecs: number, minSecs = 0.02): SegmentEdit | null {
  const b = boundaries(segs).find((x) => x.after === after);
  if (!b || Math.abs(b.secs - toSecs) < minSecs) return null;
  return { edit: 'move_boundary', after, to_secs: round3(toSecs) };
}

export const mergeEdit = (first: number): SegmentEdit => ({ edit: 'merge', first });

export const splitEdit = (segment: number, atSecs: number): SegmentEdit => ({
  edit: 'split',
  segment,
  at_secs: round3(atSecs),
});

/** Relabelling flips between free space and in contact. */
export function relabelEdit(segs: Segment[], segment: number): SegmentEdit | null {
  const s = segs[segment];
  if (!s) return null;
  return { edit: 'relabel', segment, label: s.label === 'free_space' ? 'in_contact' : 'free_space' };
}

const round3 = (x: number) => Math.round(x * 1000) / 1000;

/** What an edit does, in words (for the history and for a refusal shown beside it). */
export function editWords(e: SegmentEdit | { edit: string; [k: string]: unknown }): string {
  switch (e.edit) {
    case 'move_boundary':
      return `move the boundary after segment ${Number(e.after) + 1} to ${Number(e.to_secs).toFixed(2)} s`;
    case 'merge':
      return `merge segments ${Number(e.first) + 1} and ${Number(e.first) + 2}`;
    case 'split':
      return `split segment ${Number(e.segment) + 1} at ${Number(e.at_secs).toFixed(2)} s`;
    case 'relabel':
      return `mark segment ${Number(e.segment) + 1} as ${e.label === 'free_space' ? 'free space' : 'in contact'}`;
    case 'undo':
      return `undo (back to revision ${String(e.restores)})`;
    case 'automatic':
      return 'as segmented automatically';
    default:
      return e.edit;
  }
}
