import { useEffect, useReducer, useRef } from 'preact/hooks';
import type { Store } from './store';

/** Re-renders the component when the store changes. */
export function useStore(store: Store): Store {
  const [, bump] = useReducer((x: number, _: void) => x + 1, 0);
  useEffect(() => store.subscribe(() => bump()), [store]);
  return store;
}

/** Calls `f` once per animation frame while mounted (the live views' clock). */
export function useFrame(f: (now: number) => void): void {
  const ref = useRef(f);
  ref.current = f;
  useEffect(() => {
    let id = 0;
    const loop = (now: number) => {
      ref.current(now);
      id = requestAnimationFrame(loop);
    };
    id = requestAnimationFrame(loop);
    return () => cancelAnimationFrame(id);
  }, []);
}

/** Calls `f` every `ms` while mounted. */
export function useInterval(f: () => void, ms: number): void {
  const ref = useRef(f);
  ref.current = f;
  useEffect(() => {
    const id = setInterval(() => ref.current(), ms);
    return () => clearInterval(id);
  }, [ms]);
}

/** A job's progress as a fraction (null when its total is unknown). */
export function fraction(done: number, total: number): number | null {
  return total > 0 ? Math.min(1, done / total) : null;
}
