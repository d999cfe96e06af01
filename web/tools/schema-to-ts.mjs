// Turns the protocol's one source, protocol/protocol.schema.json, into TypeScript types:
// web/src/protocol.ts (one `export type` per $defs entry). `node tools/schema-to-ts.mjs` writes
// it; `--check` fails when the file differs from what the schema gives (build.mjs runs the
// generator, the test suite runs --check and tsc).
import { readFileSync, writeFileSync } from 'node:fs';

const here = new URL('..', import.meta.url).pathname;
const schemaPath = here + '../protocol/protocol.schema.json';
const outPath = here + 'src/protocol.ts';
const schema = JSON.parse(readFileSync(schemaPath, 'utf8'));

function literal(v) { return v === null ? 'null' : JSON.stringify(v); }

function type(s, indent) {
  if (s.$ref) return s.$ref.replace('#/$defs/', '');
  if ('const' in s) return literal(s.const);
  if (s.enum) return s.enum.map(literal).join(' | ');
  if (s.oneOf) return s.oneOf.map((x) => type(x, indent)).join(' | ');
  switch (s.type) {
    case 'null': return 'null';
    case 'boolean': return 'boolean';
    case 'string': return 'string';
    case 'number': case 'integer': return 'number';
    case 'array':
      if (s.prefixItems) return '[' + s.prefixItems.map((x) => type(x, indent)).join(', ') + ']';
      return wrap(type(s.items ?? {}, indent)) + '[]';
    case 'object': {
      const required = new Set(s.required ?? []);
      const pad = '  '.repeat(indent + 1);
      const lines = Object.entries(s.properties ?? {}).map(
        ([k, v]) => `${pad}${k}${required.has(k) ? '' : '?'}: ${type(v, indent + 1)};`);
      if (s.additionalProperties !== false) lines.push(`${pad}[key: string]: unknown;`);
      return '{\n' + lines.join('\n') + '\n' + '  '.repeat(indent) + '}';
    }
    default: return 'unknown';
  }
}
function wrap(t) { return /[|&]/.test(t) ? `(${t})` : t; }

let out = '// Generated from protocol/protocol.schema.json by web/tools/schema-to-ts.mjs: do not edit.\n' +
  '// The wire protocol (docs/protocol.md); the server is tested against the same schema.\n';
for (const [name, def] of Object.entries(schema.$defs)) {
  if (def.$comment) out += `\n/** ${def.$comment} */`;
  out += `\nexport type ${name} = ${type(def, 0)};\n`;
}

if (process.argv.includes('--check')) {
  const current = readFileSync(outPath, 'utf8');
  if (current !== out) {
    console.error(`${outPath} is stale: run node web/tools/schema-to-ts.mjs`);
    process.exit(1);
  }
  console.log(`${outPath} matches the schema`);
} else {
  writeFileSync(outPath, out);
  console.log(`wrote ${outPath}`);
}
