// web/build.mjs — bundles the editor page of `pandas serve`: web/src/main.js (+ three.js from
// node_modules) -> OUT/app.js with esbuild, and web/index.html -> OUT/index.html.
//   node web/build.mjs OUT      (make web: OUT = BUILD/web)
import { build } from 'esbuild';
import { copyFileSync, mkdirSync } from 'node:fs';
import { dirname, join } from 'node:path';
import { fileURLToPath } from 'node:url';

const here = dirname(fileURLToPath(import.meta.url));
const out = process.argv[2] || join(here, '..', 'build', 'web');
mkdirSync(out, { recursive: true });
await build({
  entryPoints: [join(here, 'src', 'main.js')],
  bundle: true,
  minify: true,
  format: 'iife',
  target: 'es2020',
  outfile: join(out, 'app.js'),
  logLevel: 'warning',
});
copyFileSync(join(here, 'index.html'), join(out, 'index.html'));
console.log(`web: ${out}/index.html, ${out}/app.js`);
