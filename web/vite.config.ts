import { defineConfig } from 'vitest/config';

// The app is served by the `studio` binary from `web/dist` (index.html at `/`, the hashed
// bundle under `/assets/`). JSX is Preact's.
export default defineConfig({
  oxc: { jsx: { runtime: 'automatic', importSource: 'preact' } },
  build: {
    outDir: 'dist',
    emptyOutDir: true,
    target: 'es2022',
    chunkSizeWarningLimit: 2000,
  },
  test: {
    include: ['test/**/*.test.ts'],
    environment: 'node',
  },
});
