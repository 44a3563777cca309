// A correction request in plain words: what the robot was doing, what it expected, what it
// observed instead (the prompt's first lines).
import { EC_NAMES, eventWords } from './graph';

const EXPECTED: Record<string, string> = {
  making_contact: 'a new contact',
  breaking_contact: 'the contact to break',
  gripper_close: 'the gripper to close',
  gripper_open: 'the gripper to open',
  done: 'the step to finish',
};
const OBSERVED: Record<string, string> = {
  making_contact: 'a new contact',
  breaking_contact: 'the contact breaking',
  gripper_close: 'the gripper closing',
  gripper_open: 'the gripper opening',
  done: 'the step finishing',
  timeout: 'nothing happening in the time allowed',
  alignment_failed: 'that the wrist camera could not find the scene it was taught in (moved too far, or out of view)',
};
const snake = (e: string) => e.replace(/([a-z])([A-Z])/g, '$1_$2').toLowerCase();

/** The request in plain words: what the robot was doing, expected, and saw instead. */
export function promptWords(c: { node: string; expected: string; observed: string; request: Record<string, any> }) {
  const kind = EC_NAMES[c.request?.kind] ?? c.request?.kind ?? 'a';
  const obs = c.request?.observed;
  const o = obs?.kind === 'event' ? snake(String(obs.event)) : obs?.kind ? snake(String(obs.kind)) : snake(c.observed);
  const e = snake(String(c.request?.expected ?? c.expected));
  return {
    doing: `It was running step ${c.node} (a ${kind} primitive).`,
    expected: `It expected ${EXPECTED[e] ?? eventWords(e)}.`,
    observed: `Instead it observed ${OBSERVED[o] ?? eventWords(o)}.`,
  };
}


/** The reason a request's message gives in parentheses at its end, if any. */
export function requestReason(message: string): string | null {
  const m = /\(([^()]*(?:\([^()]*\)[^()]*)*)\)\s*$/.exec(message);
  return m ? m[1] : null;
}
