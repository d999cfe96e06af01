// Headless Chromium for the browser tests: Debian's /usr/bin/chromium (DEIMOS_CHROMIUM
// overrides) through playwright-core, a fresh profile, no network of its own, software WebGL.
import { chromium } from 'playwright-core';
import { mkdtempSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';

export async function launch(viewport) {
  const profile = mkdtempSync(join(tmpdir(), 'deimos-chromium-'));
  const context = await chromium.launchPersistentContext(profile, {
    executablePath: process.env.DEIMOS_CHROMIUM || '/usr/bin/chromium',
    headless: true,
    args: ['--no-sandbox', '--disable-background-networking', '--disable-component-update', '--disable-sync',
           '--disable-quic', '--use-angle=swiftshader', '--enable-unsafe-swiftshader', '--ignore-gpu-blocklist'],
    viewport,
  });
  // Software WebGL renders a few frames a second when two browsers share two cores, and a
  // click waits for the element to be stable over animation frames: the actions' own limit is
  // 2 min (every wait the scripts judge by is for a state of the page or the server).
  context.setDefaultTimeout(120000);
  return {
    context,
    async close() {
      await context.close();
      rmSync(profile, { recursive: true, force: true });
    },
  };
}
