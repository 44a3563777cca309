import { describe, expect, it } from 'vitest';
import {
  boundaries,
  boundaryNear,
  dragEdit,
  editWords,
  mergeEdit,
  relabelEdit,
  type Segment,
  segmentAt,
  splitEdit,
} from '../src/segments';

const seg = (a: number, b: number, label: Segment['label']): Segment => ({
  start: a * 1000,
  end: b * 1000,
  start_secs: a,
  end_secs: b - 0.001,
  label,
});
const segs = [seg(0.5, 3.27, 'free_space'), seg(3.27, 8.98, 'in_contact'), seg(8.98, 9.44, 'in_contact')];

describe('segment edits', () => {
  it('finds the boundaries and the segment under the pointer', () => {
    expect(boundaries(segs)).toEqual([
      { after: 0, secs: 3.27 },
      { after: 1, secs: 8.98 },
    ]);
    expect(segmentAt(segs, 1)).toBe(0);
    expect(segmentAt(segs, 3.27)).toBe(1);
    expect(segmentAt(segs, 9.43)).toBe(2);
    expect(segmentAt(segs, 0.1)).toBe(-1);
    expect(segmentAt(segs, 12)).toBe(-1);
  });

  it('picks up the nearest boundary within the tolerance only', () => {
    expect(boundaryNear(segs, 3.3, 0.1)).toBe(0);
    expect(boundaryNear(segs, 8.9, 0.1)).toBe(1);
    expect(boundaryNear(segs, 6, 0.1)).toBeNull();
  });

  it('makes the edits the API takes', () => {
    expect(dragEdit(segs, 0, 3.5004)).toEqual({ edit: 'move_boundary', after: 0, to_secs: 3.5 });
    expect(dragEdit(segs, 0, 3.275)).toBeNull(); // a click, not a drag
    expect(dragEdit(segs, 5, 3.5)).toBeNull(); // no such boundary
    expect(mergeEdit(1)).toEqual({ edit: 'merge', first: 1 });
    expect(splitEdit(1, 5.12345)).toEqual({ edit: 'split', segment: 1, at_secs: 5.123 });
    expect(relabelEdit(segs, 0)).toEqual({ edit: 'relabel', segment: 0, label: 'in_contact' });
    expect(relabelEdit(segs, 1)).toEqual({ edit: 'relabel', segment: 1, label: 'free_space' });
    expect(relabelEdit(segs, 9)).toBeNull();
  });

  it('says each edit in words, numbered as the technician sees them', () => {
    expect(editWords(mergeEdit(1))).toBe('merge segments 2 and 3');
    expect(editWords({ edit: 'move_boundary', after: 0, to_secs: 3.5 })).toBe(
      'move the boundary after segment 1 to 3.50 s',
    );
    expect(editWords({ edit: 'undo', restores: 1 })).toBe('undo (back to revision 1)');
  });
});
