import { describe, expect, it } from 'vitest';
import { isMotion, SPEEDS, velocityOf } from '../src/guiding';
import { promptWords, requestReason } from '../src/words';

describe('guiding by keys', () => {
  it('adds the held keys into one velocity at the chosen speed', () => {
    expect(velocityOf(new Set(), SPEEDS[1])).toBeNull();
    expect(velocityOf(new Set(['KeyQ']), SPEEDS[1])).toBeNull(); // not a motion key
    const v = velocityOf(new Set(['KeyW', 'KeyR', 'KeyU']), SPEEDS[0]);
    expect(v).toEqual({ linear_m_s: [0.01, 0, 0.01], angular_deg_s: [0, 0, 8] });
    // Opposite keys cancel: the hand is asked to stay.
    const still = velocityOf(new Set(['KeyW', 'KeyS']), SPEEDS[2])!;
    expect(still.linear_m_s.every((x) => x === 0)).toBe(true);
    expect(isMotion(still)).toBe(false);
  });

  it('lets a newer motion replace a waiting one, but never a stop or the gripper', () => {
    expect(isMotion({ linear_m_s: [0, 0, 0.03] })).toBe(true);
    expect(isMotion({ angular_deg_s: [0, 0, -20] })).toBe(true);
    expect(isMotion({ linear_m_s: [0, 0, 0] })).toBe(false);
    expect(isMotion({ stop: true })).toBe(false);
    expect(isMotion({ gripper: 1 })).toBe(false);
  });
});

describe('the correction prompt', () => {
  it('says what the robot was doing, expected and observed, in words', () => {
    const w = promptWords({
      node: 'p2',
      expected: 'BreakingContact',
      observed: 'MakingContact',
      request: { kind: 'plane', expected: 'breaking_contact', observed: { kind: 'event', event: 'making_contact' } },
    });
    expect(w).toEqual({
      doing: 'It was running step p2 (a plane primitive).',
      expected: 'It expected the contact to break.',
      observed: 'Instead it observed a new contact.',
    });
    const t = promptWords({ node: 'p4', expected: 'BreakingContact', observed: 'Timeout', request: { kind: 'rotation', observed: { kind: 'timeout' } } });
    expect(t.observed).toBe('Instead it observed nothing happening in the time allowed.');
    const a = promptWords({ node: 'p1', expected: 'MakingContact', observed: 'a failed alignment', request: { kind: 'free_space', expected: 'making_contact', observed: { kind: 'alignment_failed' } } });
    expect(a).toEqual({
      doing: 'It was running step p1 (a free space primitive).',
      expected: 'It expected a new contact.',
      observed: 'Instead it observed that the wrist camera could not find the scene it was taught in (moved too far, or out of view).',
    });
    expect(
      requestReason("free-space primitive 'p1' expected MakingContact but observed a failed alignment; demonstrate a correction from here (no visual alignment: the estimate moves the scene 150 mm and 0°, beyond 150 mm and 45°: a mismatch, not the scene)"),
    ).toBe('no visual alignment: the estimate moves the scene 150 mm and 0°, beyond 150 mm and 45°: a mismatch, not the scene');
    expect(requestReason('no reason here')).toBeNull();
  });
});
