// Builds the client into dist/: app.js (with the emulation chunk split off), sender.worker.js,
// index.html, the replay page (replay.js, replay.html, uPlot's stylesheet) and the lobby (lobby.js, lobby.html). `node build.mjs` (scripts/setup runs it); `--check` also type-checks with tsc.
import { build } from 'esbuild';
import { copyFileSync, mkdirSync } from 'node:fs';
import { execFileSync } from 'node:child_process';

const here = new URL('.', import.meta.url).pathname;
mkdirSync(here + 'dist', { recursive: true });
// The protocol's types from its schema (protocol/protocol.schema.json -> src/protocol.ts).
execFileSync(process.execPath, [here + 'tools/schema-to-ts.mjs'], { stdio: 'inherit' });
if (process.argv.includes('--check')) {
  execFileSync(process.execPath, [here + 'node_modules/typescript/bin/tsc', '-p', here + 'tsconfig.json'], { stdio: 'inherit' });
}
await build({
  entryPoints: { app: here + 'src/main.ts', 'sender.worker': here + 'src/sender.worker.ts', replay: here + 'src/replay.ts',
    lobby: here + 'src/lobby.ts' },
  outdir: here + 'dist',
  bundle: true,
  splitting: true,
  format: 'esm',
  target: 'es2022',
  sourcemap: true,
  minify: true,
  logLevel: 'warning',
});
copyFileSync(here + 'index.html', here + 'dist/index.html');
copyFileSync(here + 'replay.html', here + 'dist/replay.html');
copyFileSync(here + 'lobby.html', here + 'dist/lobby.html');
copyFileSync(here + 'node_modules/uplot/dist/uPlot.min.css', here + 'dist/uPlot.min.css');
console.log('web client built in ' + here + 'dist');
