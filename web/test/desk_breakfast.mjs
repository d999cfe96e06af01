// The whole breakfast at a desk, in Chromium: a newcomer opens the lobby, makes a room with "set the
// breakfast table", gives a pseudonym, and with keyboard and mouse only carries the bowl, the cup
// and the spoon from the sink area to their places on the island, until the simulation judges the
// task done; back in the lobby, the leaderboard shows them. Meanwhile a second browser drives the
// main room. Prints one JSON object of measurements; the C++ test (browser_test) judges them.
//
// How the person moves: a held key moves the feet or the selected hand each rendered frame (so
// by less on a loaded machine); the script holds it until the page's own desk state is near the
// goal, then finishes with Shift+key steps, which move by a fixed amount per press. The goals
// are the places the scripted person of worlds/kitchen/scripts/*_to_island.json uses, in the
// world's coordinates. Every wait is for a state of the page or the server, never a fixed time.
// Usage: node desk_breakfast.mjs BASE_URL OUT_DIR
import { mkdirSync } from 'node:fs';
import { join } from 'node:path';
import { launch } from './chromium.mjs';

const [base, out] = process.argv.slice(2);
mkdirSync(out, { recursive: true });
const browser = await launch({ width: 640, height: 400 });
const second = await launch({ width: 400, height: 260 });  // the other person, in another room
const result = { errors: [], steps: [] };
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));
const NUDGE_HAND = 0.005, NUDGE_WALK = 0.01, NUDGE_TURN = Math.PI / 180;  // desk_input.ts

let page;
const state = () => page.evaluate(() => window.deimos.state);
const deskNow = () => page.evaluate(() => JSON.parse(JSON.stringify(window.deimosDesk)));
async function until(done, what, ms = 60000) {
  const end = Date.now() + ms;
  let s = await state();
  while (!done(s)) {
    if (Date.now() > end) throw new Error(`${what}: not reached in ${ms / 1000} s; the state: ${JSON.stringify({ base: s.base, arms: s.arms, task: s.task, objects: s.objects, fps: await page.evaluate(() => window.deimos.fps) })}`);
    await sleep(50);
    s = await state();
  }
  return s;
}

// Brings `expr` (over the desk `d`) to `goal`: `plus` increases it, `minus` decreases it, a
// Shift step changes it by `step`. Holds the key while far (stopping `margin` short), then steps.
async function drive(expr, goal, plus, minus, step, margin) {
  const value = () => page.evaluate((expr) => new Function('d', `return ${expr};`)(window.deimosDesk), expr);
  let error = goal - (await value());
  if (Math.abs(error) > margin) {
    const key = error > 0 ? plus : minus, sign = Math.sign(error);
    await page.keyboard.down(key);
    await page.waitForFunction(({ expr, goal, sign, margin }) =>
      sign * (goal - new Function('d', `return ${expr};`)(window.deimosDesk)) < margin, { expr, goal, sign, margin },
    { polling: 'raf', timeout: 60000 });
    await page.keyboard.up(key);
    error = goal - (await value());
  }
  const n = Math.round(Math.abs(error) / step);
  if (n > 0) {
    await page.keyboard.down('Shift');
    for (let i = 0; i < n; ++i) await page.keyboard.press(error > 0 ? plus : minus);
    await page.keyboard.up('Shift');
  }
  return goal - (await value());
}

let stage = { p: [0, 0, 0], yaw: 0 };
const toStage = ([x, y]) => {
  const c = Math.cos(stage.yaw), s = Math.sin(stage.yaw), dx = x - stage.p[0], dy = y - stage.p[1];
  return [c * dx + s * dy, -s * dx + c * dy];
};
// The feet to a world point, heading `yaw` (0: towards the sink, π: towards the island). First to
// the middle of the kitchen along the current heading (so that a turn sweeps nothing), then the
// turn, sideways, forward, and sideways again (the heading is only within half a degree).
async function walkTo(xy, yaw) {
  const d0 = await deskNow();
  const wrap = (a) => Math.atan2(Math.sin(a), Math.cos(a));
  const heading = d0.yaw + wrap(yaw - stage.yaw - d0.yaw);  // the desk's yaw to face `yaw`
  const alongX = (yaw) => (Math.cos(yaw) > 0 ? ['KeyW', 'KeyS'] : ['KeyS', 'KeyW']);  // the keys that walk +x, -x
  if (Math.abs(heading - d0.yaw) > 0.05) {
    await drive('d.x', toStage([0.1, 0])[0], ...alongX(d0.yaw), NUDGE_WALK, 0.15);
    await drive('d.yaw', heading, 'KeyQ', 'KeyE', NUDGE_TURN, 0.15);
  }
  const [gx, gy] = toStage(xy);
  const alongY = Math.cos(heading) > 0 ? ['KeyA', 'KeyD'] : ['KeyD', 'KeyA'];
  // Held keys stop well short (a slow machine renders few frames, and a frame walks up to 8 cm),
  // steps do the rest: the last approach to a counter never overshoots into it.
  await drive('d.y', gy, ...alongY, NUDGE_WALK, 0.15);
  await drive('d.x', gx, ...alongX(heading), NUDGE_WALK, 0.15);
  await drive('d.y', gy, ...alongY, NUDGE_WALK, 0.0);
  await still();
}

// The robot's base follows the person's feet: until it stands still (under 2 mm in 10 ticks).
async function still() {
  let last = await state();
  await until((s) => {
    if (s.tick < last.tick + 10) return false;
    const moved = Math.hypot(s.base[0] - last.base[0], s.base[1] - last.base[1]);
    last = s;
    return moved < 0.002;
  }, 'the base standing still');
}

// The selected hand to a world point (tool centre), through its body-frame coordinates.
async function handTo(i, xyz) {
  const d = await deskNow();
  const [sx, sy] = toStage([xyz[0], xyz[1]]);
  const c = Math.cos(d.yaw), s = Math.sin(d.yaw), dx = sx - d.x, dy = sy - d.y;
  const bx = c * dx + s * dy, by = -s * dx + c * dy;
  const h = `d.hands[${i}]`;
  // Up first when going up, down last when going down: the gripper never sweeps through the counter.
  const z = () => drive(`${h}.z`, xyz[2], 'KeyU', 'KeyO', NUDGE_HAND, 0.06);
  if (xyz[2] > d.hands[i].z) await z();
  await drive(`${h}.x`, bx, 'KeyI', 'KeyK', NUDGE_HAND, 0.06);
  await drive(`${h}.y`, by, 'KeyJ', 'KeyL', NUDGE_HAND, 0.06);
  if (xyz[2] <= d.hands[i].z) await z();
}

const armOf = async (hand) => page.evaluate((hand) => window.deimos.welcome.robot.arms.findIndex((a) => a.hand === hand), hand);
// Until the arm has reached its target (the palm within `tol`), attached.
const reached = (arm, tol = 0.01) => until((s) => s.arms[arm].attached && s.arms[arm].error < tol, `arm ${arm} at its target`);

// The selected hand in, beside the body and above the counters, out of the way of the other.
async function home(i) {
  await drive(`d.hands[${i}].z`, 1.05, 'KeyU', 'KeyO', NUDGE_HAND, 0.06);
  await drive(`d.hands[${i}].x`, 0.45, 'KeyI', 'KeyK', NUDGE_HAND, 0.06);
  await drive(`d.hands[${i}].y`, i === 0 ? 0.35 : -0.35, 'KeyJ', 'KeyL', NUDGE_HAND, 0.06);
}

// One object from the sink area to its place, with one hand: the script's numbers.
async function carry(object, hand, spot, grasp, islandSpot, place) {
  const i = hand === 'left' ? 0 : 1;
  const arm = await armOf(hand);
  await page.keyboard.press(hand === 'left' ? 'Digit1' : 'Digit2');
  const d = await deskNow();
  if (!d.hands[i].down) await page.keyboard.press('KeyG');  // the gripper points down
  await walkTo(spot, 0);
  await handTo(i, [grasp[0], grasp[1], grasp[2] + 0.12]);
  await handTo(i, grasp);
  await reached(arm, 0.006);
  // The left mouse button closes the selected gripper while held (the pointer is locked).
  await page.mouse.down({ button: 'left' });
  const held = await until((s) => s.arms[arm].holding === object, `${hand} gripper holding the ${object}`, 20000);
  await handTo(i, [grasp[0] - 0.05, grasp[1], grasp[2] + 0.16]);
  await walkTo(islandSpot, Math.PI);
  await handTo(i, [place[0], place[1], place[2] + 0.1]);
  await handTo(i, place);
  await reached(arm, 0.01);
  await page.mouse.up({ button: 'left' });
  const let_go = await until((s) => s.arms[arm].holding === null, `${hand} gripper letting the ${object} go`, 20000);
  await handTo(i, [place[0] + 0.07, place[1], place[2] + 0.18]);
  await home(i);
  const s = await state();
  result.steps.push({ object, hand, grasped_at: held.tick, placed_at: let_go.tick, placed: s.task.placed, detached: !s.arms[arm].attached });
}

try {
  // The other person: the main room, driven from a second browser the whole time.
  const other = await second.context.newPage();
  other.on('pageerror', (e) => result.errors.push(`second browser: ${e.message}`));
  await other.goto(`${base}/`);
  await other.waitForFunction(() => window.deimos?.ready && window.deimos.states > 20, null, { timeout: 90000 });
  await other.waitForSelector('#notice:not([hidden])', { timeout: 20000 });
  await other.fill('#notice-player', 'test-otter');
  await other.click('#notice-start');
  await other.waitForFunction(() => window.deimos.state.operator && window.deimos.state.input_seq > 0, null, { timeout: 30000 });
  await other.keyboard.down('KeyW');  // it walks the main room's robot a few steps forward
  await other.waitForFunction(() => window.deimos.state.base[0] > 0.55, null, { timeout: 60000 });
  await other.keyboard.up('KeyW');

  // The newcomer: the lobby, "set the breakfast table", a room of their own.
  page = await browser.context.newPage();
  page.on('pageerror', (e) => result.errors.push(`desk: ${e.message}`));
  await page.goto(`${base}/lobby.html`);
  await page.waitForFunction(() => window.deimosLobby?.ready, null, { timeout: 30000 });
  await page.selectOption('#task', 'breakfast');
  await Promise.all([page.waitForURL(/room=/, { timeout: 30000 }), page.click('#make')]);
  result.url = page.url();
  await page.waitForFunction(() => window.deimos?.ready && window.deimos.states > 20, null, { timeout: 90000 });
  await page.waitForSelector('#notice:not([hidden])', { timeout: 20000 });
  await page.fill('#notice-player', 'test-wren');
  await page.click('#notice-start');
  await page.waitForFunction(() => window.deimos.state.operator && window.deimos.state.input_seq > 0, null, { timeout: 30000 });
  stage = await page.evaluate(() => window.deimos.welcome.stage);
  result.task = await page.evaluate(() => window.deimos.welcome.world.task.name);
  const start = await state();
  // Click to take the mouse (pointer lock): its left button is the gripper from now on.
  await page.mouse.click(400, 250);
  await page.waitForFunction(() => document.pointerLockElement?.id === 'view', null, { timeout: 10000 });
  result.pointer_locked = true;
  // Both hands up first, above what stands on the counters (within the PR2's reach).
  for (const [key, i] of [['Digit1', 0], ['Digit2', 1]]) {
    await page.keyboard.press(key);
    await home(i);
  }
  // worlds/kitchen/scripts/bowl_to_island.json, cup_to_island.json, spoon_to_island.json.
  await carry('bowl', 'left', [0.70, -0.34], [1.345, -0.15, 0.97], [-0.55, -0.16], [-1.225, -0.35, 0.995]);
  await carry('cup', 'right', [0.70, -0.45], [1.358, -0.45, 0.985], [-0.55, 0.0], [-1.26, 0.0, 1.01]);
  await carry('spoon', 'left', [0.70, -0.97], [1.35, -0.78, 0.91], [-0.55, -0.31], [-1.30, -0.50, 0.935]);
  const done = await until((s) => s.task?.done, 'the breakfast judged done', 30000);
  result.done = { task: done.task, ticks: done.tick - start.tick, hud: await page.evaluate(() => document.getElementById('hud').textContent) };
  await page.screenshot({ path: join(out, 'desk_breakfast.png') });
  result.other = await other.evaluate(() => ({ operator: window.deimos.state.operator, input_seq: window.deimos.state.input_seq,
                                               base: window.deimos.state.base, room: new URLSearchParams(location.search).get('room') }));

  // Back to the lobby (leaving the room ends the episode): the leaderboard shows the pseudonym.
  await page.goto(`${base}/lobby.html`);
  await page.waitForFunction(() => (window.deimosLobby?.boards?.breakfast ?? []).some((r) => r.player === 'test-wren'), null,
    { timeout: 60000 }).catch(() => {});
  result.board = await page.evaluate(() => window.deimosLobby.boards.breakfast ?? null);
  await page.screenshot({ path: join(out, 'lobby_leaderboard.png'), fullPage: true });
} catch (e) {
  result.errors.push(String(e?.stack || e));
  if (page) await page.screenshot({ path: join(out, 'desk_breakfast_failed.png') }).catch(() => {});
} finally {
  await browser.close();
  await second.close();
}
console.log(JSON.stringify(result));
