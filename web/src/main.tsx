import { render } from 'preact';
import { useEffect, useState } from 'preact/hooks';
import { useStore } from './hooks';
import { Store } from './store';
import { AugmentView } from './views/augment';
import { CorrectionPrompt } from './views/correction';
import { PolicyView } from './views/policy';
import { RunView } from './views/run';
import { SceneView } from './views/scene';
import { SegmentsView } from './views/segments';
import { TeachView } from './views/teach';
import { Header, Notices, SignIn } from './views/shell';
import './style.css';

export const VIEWS = [
  { id: 'scene', name: 'Scene', key: 'F1' },
  { id: 'teach', name: 'Teach', key: 'F2' },
  { id: 'segments', name: 'Segments', key: 'F3' },
  { id: 'augment', name: 'Augment', key: 'F4' },
  { id: 'policy', name: 'Policy', key: 'F5' },
  { id: 'run', name: 'Run', key: 'F6' },
] as const;
export type ViewId = (typeof VIEWS)[number]['id'];

const store = new Store();
// For the browser test and for automation that watches the page.
(window as unknown as { ecStudio: Store }).ecStudio = store;

function viewFromHash(): ViewId {
  const h = location.hash.replace('#', '');
  return (VIEWS.find((v) => v.id === h)?.id ?? 'scene') as ViewId;
}

function App() {
  const st = useStore(store);
  const [view, setView] = useState<ViewId>(viewFromHash());
  useEffect(() => {
    const f = () => setView(viewFromHash());
    addEventListener('hashchange', f);
    void store.start();
    return () => removeEventListener('hashchange', f);
  }, []);
  // The e-stop's shortcut: the space bar, anywhere but in a text field (buttons take Enter).
  useEffect(() => {
    const onKey = (e: KeyboardEvent) => {
      // Typing a name keeps its spaces; everywhere else (buttons, checkboxes, selects, number
      // fields) the space bar is the e-stop.
      const t = e.target as HTMLInputElement | null;
      const typing =
        !!t && (t.tagName === 'TEXTAREA' || (t.tagName === 'INPUT' && ['text', 'search', 'password', ''].includes(t.type)));
      if (e.code === 'Space' && !typing) {
        e.preventDefault();
        e.stopPropagation();
        if (!e.repeat) void store.estop();
      }
      const v = VIEWS.find((x) => x.key === e.key);
      if (v) {
        e.preventDefault();
        location.hash = v.id;
        // The keyboard's place moves with the view.
        setTimeout(() => document.getElementById('main')?.focus(), 0);
      }
    };
    addEventListener('keydown', onKey, true);
    return () => removeEventListener('keydown', onKey, true);
  }, []);
  const go = (v: ViewId) => {
    location.hash = v;
    setView(v);
  };
  if (st.s.signedOut) return <SignIn />;
  return (
    <div class="app">
      <Header store={store} />
      <nav class="tabs" aria-label="Views">
        {VIEWS.map((v) => (
          <button
            key={v.id}
            class={view === v.id ? 'tab active' : 'tab'}
            aria-current={view === v.id ? 'page' : undefined}
            onClick={() => go(v.id)}
            title={`${v.name} (${v.key})`}
            data-view={v.id}
          >
            {v.name}
          </button>
        ))}
        <p class="hint">Space: E-STOP · Enter presses a button · F1–F6 switch views</p>
      </nav>
      <main id="main" tabIndex={-1}>
        {view === 'scene' && <SceneView store={store} />}
        {view === 'teach' && <TeachView store={store} go={go} />}
        {view === 'segments' && <SegmentsView store={store} go={go} />}
        {view === 'augment' && <AugmentView store={store} go={go} />}
        {view === 'policy' && <PolicyView store={store} />}
        {view === 'run' && <RunView store={store} />}
      </main>
      <Notices store={store} />
      {st.s.prompt && <CorrectionPrompt store={store} go={go} />}
    </div>
  );
}

render(<App />, document.getElementById('app')!);
