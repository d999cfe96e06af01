// The web client's unit tests (node's test runner): test/unit/*.test.ts bundled by esbuild (with
// three.js) into a scratch folder, then run with `node --test`. The test suite runs this.
import { build } from 'esbuild';
import { mkdtempSync, readdirSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { spawnSync } from 'node:child_process';

const here = new URL('.', import.meta.url).pathname;
const tests = readdirSync(join(here, 'unit')).filter((f) => f.endsWith('.test.ts')).map((f) => join(here, 'unit', f));
const out = mkdtempSync(join(tmpdir(), 'deimos-web-unit-'));
await build({ entryPoints: tests, outdir: out, bundle: true, platform: 'node', format: 'esm', target: 'node20',
              outExtension: { '.js': '.mjs' }, logLevel: 'warning' });
const files = readdirSync(out).filter((f) => f.endsWith('.mjs')).map((f) => join(out, f));
const run = spawnSync(process.execPath, ['--test', ...files], { stdio: 'inherit' });
process.exit(run.status ?? 1);
