// The replay page in a real browser (headless Chromium through playwright-core) against a running
// server that holds a recorded episode: it loads, the timeline scrubs, play advances at the chosen
// speed, the plots are drawn. Prints one JSON object of measurements; browser_test judges them.
// Usage: node replay.mjs PAGE_URL OUT_DIR
import { mkdirSync } from 'node:fs';
import { join } from 'node:path';
import { launch } from './chromium.mjs';

const [url, out] = process.argv.slice(2);
mkdirSync(out, { recursive: true });
const browser = await launch({ width: 1280, height: 760 });
const context = browser.context;
const result = { errors: [] };
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));
const view = (page) => page.evaluate(() => {
  const r = window.deimosReplay;
  return { index: r.index, t: r.frames.t[r.index], tick: r.frames.tick[r.index], q: r.shownQ, playing: r.playing,
           play_time: r.playTime, play_clock: r.playClock, play_frames: r.playFrames,
           slider: Number(document.getElementById('timeline').value), plots: r.plots, frames: r.frames.t.length,
           events: document.querySelectorAll('#events li').length, past: document.querySelectorAll('#events li.past').length,
           time: document.getElementById('time').textContent, error: r.error };
});

try {
  const page = await context.newPage();
  page.on('pageerror', (e) => result.errors.push(e.message));
  await page.goto(url);
  await page.waitForFunction(() => window.deimosReplay?.ready || window.deimosReplay?.error, null, { timeout: 60000 });
  result.loaded = await view(page);
  // Scrub: the slider to the middle, as a person drags it.
  await page.evaluate(() => {
    const s = document.getElementById('timeline');
    s.value = String(Math.floor(Number(s.max) / 2));
    s.dispatchEvent(new Event('input'));
  });
  result.scrubbed = await view(page);
  // Jump to an event by clicking it in the list (the grasp).
  await page.locator('#events li', { hasText: 'grasp_begin' }).first().click();
  result.at_grasp = await view(page);
  // The pick-and-places: listed, and a click goes to the gripper starting to close.
  result.picks = await page.evaluate(() => [...document.querySelectorAll('#picks li')].map((li) => li.textContent));
  await page.locator('#picks li').first().click();
  result.at_pick = await view(page);
  // Play at 2x for 1.5 s of wall clock.
  await page.selectOption('#speed', '2');
  await page.click('#play');
  // Judged by the page's own clock and frame count, never by wall time: a busy machine renders
  // fewer frames, each advancing the episode by what the page's clock says.
  await page.waitForFunction(() => window.deimosReplay.playFrames >= 5, null, { timeout: 120000 });
  const before = await view(page);
  await page.waitForFunction((n) => window.deimosReplay.playFrames >= n + 30, before.play_frames, { timeout: 120000 });
  const after = await view(page);
  result.play = { before, after, playing: after.playing };
  await page.keyboard.press('Space');  // pause
  result.paused = await view(page);
  // The end: the cup on the island, for the picture.
  await page.evaluate(() => window.deimosReplay.seek(1e9));
  await sleep(300);
  result.end = await view(page);
  await page.screenshot({ path: join(out, 'replay.png') });
  // An episode that is not there says so.
  const missing = await context.newPage();
  await missing.goto(url.replace(/episode=\d+/, 'episode=999'));
  await missing.waitForFunction(() => window.deimosReplay?.error, null, { timeout: 30000 });
  result.missing = await missing.evaluate(() => window.deimosReplay.error);
} catch (e) {
  result.errors.push(String(e?.stack || e));
} finally {
  await browser.close();
}
console.log(JSON.stringify(result));
