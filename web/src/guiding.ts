// Guiding's logic: the keys and speeds a technician moves the hand with, the velocity held keys
// ask for, and which requests a newer one may replace.

export const SPEEDS = [
  { name: 'fine', m_s: 0.01, deg_s: 8 },
  { name: 'normal', m_s: 0.03, deg_s: 20 },
  { name: 'fast', m_s: 0.08, deg_s: 45 },
];

/** Keys → a unit motion: [linear x y z, angular x y z] (base frame). */
export const KEYS: Record<string, [number, number, number, number, number, number]> = {
  KeyW: [1, 0, 0, 0, 0, 0],
  KeyS: [-1, 0, 0, 0, 0, 0],
  KeyA: [0, 1, 0, 0, 0, 0],
  KeyD: [0, -1, 0, 0, 0, 0],
  KeyR: [0, 0, 1, 0, 0, 0],
  KeyF: [0, 0, -1, 0, 0, 0],
  KeyJ: [0, 0, 0, 1, 0, 0],
  KeyL: [0, 0, 0, -1, 0, 0],
  KeyI: [0, 0, 0, 0, 1, 0],
  KeyK: [0, 0, 0, 0, -1, 0],
  KeyU: [0, 0, 0, 0, 0, 1],
  KeyO: [0, 0, 0, 0, 0, -1],
};

/** A moving velocity target (one that a newer one may replace); stops and the gripper are not. */
export function isMotion(body: Record<string, unknown>): boolean {
  const v = [...((body.linear_m_s as number[]) ?? []), ...((body.angular_deg_s as number[]) ?? [])];
  return v.some((x) => x !== 0);
}

/** The velocity the held keys ask for at `speed`, or null when none is held. */
export function velocityOf(held: Set<string>, speed: (typeof SPEEDS)[number]) {
  const v = [0, 0, 0, 0, 0, 0];
  let any = false;
  for (const k of held) {
    const m = KEYS[k];
    if (!m) continue;
    any = true;
    for (let i = 0; i < 6; i++) v[i] += m[i];
  }
  if (!any) return null;
  return {
    linear_m_s: v.slice(0, 3).map((x) => x * speed.m_s),
    angular_deg_s: v.slice(3).map((x) => x * speed.deg_s),
  };
}

