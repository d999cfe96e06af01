// "Put the cup in the drawer", watched: a spectator's page in a cup-in-drawer room while the C++
// test drives the scripted person through it over the operator's WebSocket. Reads where the
// page draws the cup's ghost (a child of the drawer) with the drawer open and still, and again
// once the simulation has judged the task done. Prints one JSON object of measurements; the C++
// test (browser_test) judges them.
// Usage: node drawer.mjs BASE_URL OUT_DIR ROOM TOKEN
import { mkdirSync } from 'node:fs';
import { join } from 'node:path';
import { launch } from './chromium.mjs';

const [base, out, room, token] = process.argv.slice(2);
mkdirSync(out, { recursive: true });
const browser = await launch({ width: 960, height: 600 });
const result = { errors: [] };
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

try {
  const page = await browser.context.newPage();
  page.on('pageerror', (e) => result.errors.push(`spectator: ${e.message}`));
  await page.goto(`${base}/?room=${room}&token=${token}&role=spectator`);
  await page.waitForFunction(() => window.deimos?.ready && window.deimos.states > 20, null, { timeout: 120000 });
  // What the page shows now: the drawer's joint as the last state has it, the ghost as drawn.
  const look = () => page.evaluate(() => {
    const s = window.deimos.state;
    const [ghost] = window.deimosGhosts();
    return { tick: s.tick, q: s.furniture_q[0], task: s.task, ghost: ghost?.p ?? null, visible: ghost?.visible ?? null,
             hud: document.getElementById('hud').textContent };
  });
  // The drawer pulled open and still (the person is fetching the cup): two looks 20 ticks apart
  // with the same opening, so the drawn drawer has caught up with the states.
  let before = await look();
  for (let i = 0; i < 2400; ++i) {
    await sleep(50);
    const now = await look();
    if (now.tick < before.tick + 20) continue;
    if (now.q > 0.3 && Math.abs(now.q - before.q) < 1e-4 && !now.task?.placed?.[0]) {
      await page.waitForFunction((t) => window.deimos.state.tick > t + 2, now.tick, { timeout: 60000 });
      result.open = await look();
      break;
    }
    before = now;
  }
  if (!result.open) result.errors.push(`the drawer was never seen open and still (last: ${JSON.stringify(before)})`);
  await page.screenshot({ path: join(out, 'drawer_open.png') });
  // Until the simulation judges the task done: the cup in the drawer, the drawer shut.
  // (then the heads-up display, which shows the moment being drawn, a little behind the states)
  await page.waitForFunction(() => window.deimos.state?.task?.done, null, { timeout: 180000 });
  const done = (await look()).tick;
  await page.waitForFunction((t) => window.deimos.state.tick > t + 20, done, { timeout: 60000 });
  await page.waitForFunction(() => document.getElementById('hud').textContent.includes(': done in'), null, { timeout: 60000 })
    .catch(() => {});  // judged by the test, from the HUD's text
  result.shut = await look();
  await page.screenshot({ path: join(out, 'drawer_shut.png') });
} catch (e) {
  result.errors.push(String(e?.stack ?? e));
} finally {
  await browser.close();
}
console.log(JSON.stringify(result));
