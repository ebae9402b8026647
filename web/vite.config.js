// The editor's build: `npm run build` writes dist/, which `graphrun serve` serves (and
// reads anew on each page load, so `npm run watch` and a reload show a change).
import { defineConfig } from 'vite';
import react from '@vitejs/plugin-react';

export default defineConfig({
  plugins: [react()],
  base: './',
  build: { outDir: 'dist', emptyOutDir: true, chunkSizeWarningLimit: 2500 },
});
