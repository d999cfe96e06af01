// The web client in a real browser (headless Chromium through playwright-core) against a running
// `deimos serve`: desktop keyboard and mouse, a headset emulated by IWER (entering VR through
// the page's own button, controllers driving the arms and grippers, grasping the cup, switching
// recording and marking moments with the grip buttons), and a spectator. Prints one JSON object of measurements; the C++ test (browser_test) judges them.
// Usage: node browser.mjs BASE_URL OUT_DIR
import { mkdirSync } from 'node:fs';
import { join } from 'node:path';
import { launch } from './chromium.mjs';
import * as THREE from 'three';

const [base, out] = process.argv.slice(2);
mkdirSync(out, { recursive: true });
const browser = await launch({ width: 960, height: 600 });
const context = browser.context;
const result = { errors: [] };
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

async function open(query) {
  const page = await context.newPage();
  page.on('pageerror', (e) => result.errors.push(`${query}: ${e.message}`));
  await page.goto(`${base}/${query}`);
  await page.waitForFunction(() => window.deimos?.ready && window.deimos.states > 20, null, { timeout: 60000 });
  return page;
}
const state = (page) => page.evaluate(() => window.deimos.state);
// The operator's page first says the session is recorded; nothing is sent until the person
// starts. Waits 30 states with the notice up (no input applied meanwhile), then starts.
async function startRecorded(page) {
  await page.waitForSelector('#notice:not([hidden])', { timeout: 20000 });
  const seq0 = (await state(page)).input_seq;
  const states = await page.evaluate(() => window.deimos.states);
  await page.waitForFunction((n) => window.deimos.states > n, states + 30, { timeout: 60000 });
  const seq1 = (await state(page)).input_seq;
  const text = await page.evaluate(() => document.getElementById('notice').textContent);
  await page.click('#notice-start');
  await page.waitForFunction((s) => window.deimos.state.input_seq > s, seq1, { timeout: 60000 });
  return { shown: true, held: seq0 === seq1, text, hidden_after: await page.evaluate(() => document.getElementById('notice').hidden) };
}
// The page's state once `done(state)` holds, or the last one after the server has applied
// `inputs` more of the operator's inputs (10 s of a headset's or desk's at 90 Hz): what the
// server did with the input is judged by its states and counted by its own input sequence, not
// by how long a loaded machine took to get there. (A page that stops sending gives up after 5 min.)
async function settle(page, done, inputs = 900) {
  let s = await state(page);
  const last = s.input_seq + inputs, until = Date.now() + 300000;
  while (!done(s) && s.input_seq < last && Date.now() < until) {
    await sleep(50);
    s = await state(page);
  }
  return s;
}
// Pixels of the rendered canvas matching a colour test, counted in the page.
const count = (page, test) => page.evaluate((test) => {
  const src = document.getElementById('view');
  const c = document.createElement('canvas');
  c.width = src.width; c.height = src.height;
  const g = c.getContext('2d');
  g.drawImage(src, 0, 0);
  const d = g.getImageData(0, 0, c.width, c.height).data;
  const f = new Function('r', 'g', 'b', `return ${test};`);
  let n = 0;
  for (let i = 0; i < d.length; i += 4) if (f(d[i], d[i + 1], d[i + 2])) n += 1;
  return n;
}, test);
const CUP_RED = 'r > 100 && r > 1.7 * g && r > 1.7 * b';  // the cup (0.80, 0.25, 0.20), lit or shaded

try {
  // --- Desktop: keyboard walks the base, the keyboard-driven hand moves the arm. -------------
  {
    const page = await open('');
    result.notice = await startRecorded(page);
    await sleep(1500);
    // Held keys and buttons move the robot per rendered frame, which a loaded machine renders
    // fewer of: each is held until the server's states show its effect (or 20 s, then judged).
    const before = await state(page);
    await page.keyboard.down('KeyW');
    await settle(page, (s) => s.base[0] - before.base[0] > 0.25);
    await page.keyboard.up('KeyW');
    await sleep(500);
    const walked = await state(page);
    await page.keyboard.press('Digit2');  // the right hand
    // Up 8 cm in Shift steps of 5 mm (a held key moves by the frame, further on a loaded machine,
    // and the mouse drag below must stay within the arm's reach).
    await page.keyboard.down('Shift');
    for (let i = 0; i < 16; ++i) await page.keyboard.press('KeyU');
    await page.keyboard.up('Shift');
    await settle(page, (s) => s.arms[0].target[2] - walked.arms[0].target[2] > 0.075);
    const raised = await settle(page, (s) => s.arms[0].attached && s.arms[0].error < 0.01);
    // The mouse: click to take it (pointer lock), right-drag up moves the hand up, left button squeezes.
    await page.mouse.click(480, 300);
    await sleep(300);
    result.pointer_locked = await page.evaluate(() => document.pointerLockElement?.id === 'view');
    await page.mouse.move(480, 300);
    await page.mouse.down({ button: 'right' });
    for (let i = 1; i <= 10; ++i) {
      await page.mouse.move(480 - 6 * i, 300 - 6 * i);  // left and up
      await sleep(30);
    }
    await page.mouse.up({ button: 'right' });
    await page.mouse.down({ button: 'left' });
    const dragged = await settle(page, (s) => s.arms[0].gripper > 0.95 && s.arms[0].error < 0.01);
    await page.mouse.up({ button: 'left' });
    result.mouse = { target_before: raised.arms[0].target, target_after: dragged.arms[0].target,
                     attached: dragged.arms[0].attached, error: dragged.arms[0].error, gripper: dragged.arms[0].gripper };
    result.desktop = {
      base_before: before.base, base_after: walked.base,
      right_target_before: walked.arms[0].target, right_target_after: raised.arms[0].target,
      right_attached: raised.arms[0].attached, right_error: raised.arms[0].error,
    };
    await page.close();
    await sleep(500);
  }

  // --- A headset (IWER's Quest 3) and a spectator. ---------------------------------------------
  const spectator = await open('?role=spectator');
  const page = await open('?emulate');
  await startRecorded(page);
  await page.waitForSelector('#enter-vr:not([hidden])', { timeout: 20000 });
  await page.click('#enter-vr');
  await page.waitForFunction(() => window.deimos.inXR, null, { timeout: 20000 });
  result.entered_vr = true;

  // Stage (ROS: x forward, y left, z up) to local-floor (x right, y up, z back).
  const C = new THREE.Matrix4().set(0, 0, -1, 0, -1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 1);
  const toXr = (p, rpy = [0, 0, 0]) => {
    const m = new THREE.Matrix4().compose(new THREE.Vector3(...p),
      new THREE.Quaternion().setFromEuler(new THREE.Euler(rpy[0], rpy[1], rpy[2], 'ZYX')), new THREE.Vector3(1, 1, 1));
    const x = new THREE.Matrix4().copy(C).transpose().multiply(m).multiply(C);
    const pos = new THREE.Vector3(), q = new THREE.Quaternion();
    x.decompose(pos, q, new THREE.Vector3());
    return { p: pos.toArray(), q: q.toArray() };
  };
  // The grip (what the client follows) sits at an offset G from the emulated controller's own
  // pose: measure it, then place controllers so that their grips are where we want them.
  const G = {};
  for (const hand of ['left', 'right']) {
    await page.evaluate((hand) => {
      window.deimosXR.controllers[hand].position.set(0, 1, 0);
      window.deimosXR.controllers[hand].quaternion.set(0, 0, 0, 1);
    }, hand);
    // Wait for a frame with the grip at the new pose (a loaded machine renders slowly).
    await page.waitForFunction((hand) => Math.abs((window.deimos.xrGrip[hand]?.p[1] ?? 0) - 1) < 0.3, hand, { timeout: 20000 });
    await sleep(100);
    const g = await page.evaluate((hand) => window.deimos.xrGrip[hand], hand);
    const grip = new THREE.Matrix4().compose(new THREE.Vector3(...g.p), new THREE.Quaternion(...g.q), new THREE.Vector3(1, 1, 1));
    G[hand] = new THREE.Matrix4().makeTranslation(0, -1, 0).multiply(grip);  // controller^-1 * grip
  }
  const setPose = (who, p, rpy) => page.evaluate(({ who, pose }) => {
    const d = window.deimosXR;
    const target = who === 'head' ? d : d.controllers[who];
    target.position.set(...pose.p);
    target.quaternion.set(...pose.q);
  }, { who, pose: controllerFor(who, toXr(p, rpy)) });
  function controllerFor(who, grip) {
    if (who === 'head') return grip;
    const X = new THREE.Matrix4().compose(new THREE.Vector3(...grip.p), new THREE.Quaternion(...grip.q), new THREE.Vector3(1, 1, 1));
    X.multiply(G[who].clone().invert());
    const pos = new THREE.Vector3(), q = new THREE.Quaternion();
    X.decompose(pos, q, new THREE.Vector3());
    return { p: pos.toArray(), q: q.toArray() };
  }
  // Moves smoothly (as a person would), 30 steps per second.
  const move = async (who, from, to, rpy, seconds) => {
    const n = Math.max(1, Math.round(seconds * 30));
    for (let i = 1; i <= n; ++i) {
      const s = i / n, m = s * s * (3 - 2 * s);
      await setPose(who, from.map((v, k) => v + m * (to[k] - v)), rpy);
      await sleep(33);
    }
  };
  const trigger = async (hand, from, to, seconds) => {
    const n = Math.max(1, Math.round(seconds * 30));
    for (let i = 1; i <= n; ++i) {
      await page.evaluate(({ hand, v }) => window.deimosXR.controllers[hand].updateButtonValue('trigger', v),
        { hand, v: from + (i / n) * (to - from) });
      await sleep(33);
    }
  };

  // The right controller to a reachable point (stage: 0.6 ahead, 0.25 right, 1.0 up).
  await setPose('head', [0, 0, 1.64]);
  await setPose('left', [0.6, 0.25, 1.0]);
  await move('right', [0.6, -0.25, 1.0], [0.6, -0.25, 1.0], [0, 0, 0], 0.1);
  let s = await settle(page, (s) => s.arms[0].attached && s.arms[0].error < 0.01);
  result.reach = { attached: s.arms[0].attached, error: s.arms[0].error, target: s.arms[0].target };
  // Squeeze: the gripper closes (nothing in it).
  await trigger('right', 0, 1, 0.5);
  result.squeeze = { gripper: (await settle(page, (s) => s.arms[0].gripper > 0.95)).arms[0].gripper };
  await trigger('right', 1, 0, 0.3);
  result.open = { gripper: (await settle(page, (s) => s.arms[0].gripper < 0.05)).arms[0].gripper };

  // The delay from a controller move to the rendered arm: the right controller steps 4 cm
  // sideways and back, ten times; each frame's drawn tip (status.trace) says when the arm began
  // to move (1 mm) and when it was half-way. Measured by the page's own clock.
  await page.evaluate(() => { window.deimos.trace = []; });
  const steps = [];
  for (let i = 0; i < 10; ++i) {
    const y = i % 2 === 0 ? -0.21 : -0.25;
    // Where the arm was last drawn (after a frame has been drawn since the trace began: a loaded
    // machine may not have drawn one yet).
    await page.waitForFunction(() => window.deimos.trace.length > 0, null, { timeout: 30000 });
    const before = await page.evaluate(() => window.deimos.trace.at(-1).tip);
    const pose = controllerFor('right', toXr([0.6, y, 1.0]));
    const t0 = await page.evaluate((pose) => {
      const c = window.deimosXR.controllers.right;
      c.position.set(...pose.p);
      c.quaternion.set(...pose.q);
      return performance.now();
    }, pose);
    // Until a drawn frame shows the arm half-way (or 30 s: then the step is reported unseen),
    // then until the arm has settled: judged by frames and states, not by the wall clock.
    await page.waitForFunction(({ t0, y0 }) => window.deimos.trace.some((f) => f.at >= t0 && Math.abs(f.tip[1] - y0) >= 0.02),
      { t0, y0: before[1] }, { timeout: 30000 }).catch(() => {});
    await settle(page, (s) => s.arms[0].error < 0.005);
    const trace = await page.evaluate((t0) => window.deimos.trace.filter((f) => f.at >= t0), t0);
    const moved = (f, d) => Math.abs(f.tip[1] - before[1]) >= d;
    const first = trace.find((f) => moved(f, 0.001));
    const half = trace.find((f) => moved(f, 0.02));
    steps.push({ first_ms: first ? first.at - t0 : null, half_ms: half ? half.at - t0 : null, frames: trace.length,
                 span_ms: trace.length ? trace.at(-1).at - t0 : 0,
                 first_frame: first ? trace.indexOf(first) + 1 : null });
  }
  result.arm_delay = { steps, draw_delay_ms: await page.evaluate(() => window.deimos.drawDelayMs) };
  await page.evaluate(() => { window.deimos.trace = null; });

  // To the sink area, the cup by its rim, lift.
  await move('head', [0, 0, 1.64], [0.3, -0.45, 1.64], [0, 0, 0], 1.5);
  await move('right', [0.6, -0.25, 1.0], [0.958, -0.45, 1.10], [Math.PI / 2, Math.PI / 2, 0], 1.5);
  await sleep(800);
  await move('right', [0.958, -0.45, 1.10], [0.958, -0.45, 0.985], [Math.PI / 2, Math.PI / 2, 0], 1.0);
  await sleep(800);
  const cupBefore = (await state(page)).objects[0];
  await trigger('right', 0, 1, 0.5);
  // The fingers close at the PR2's speed (1.1 s from open): lift once the cup is held and they
  // have stopped on it, judged by the states.
  await settle(page, (s) => s.arms[0].holding === 'cup');
  await sleep(500);
  await move('right', [0.958, -0.45, 0.985], [0.90, -0.45, 1.15], [Math.PI / 2, Math.PI / 2, 0], 1.0);
  s = await settle(page, (s) => Math.abs(s.arms[0].target[2] - 1.15) < 0.005 && s.arms[0].error < 0.02);
  result.grasp = { holding: s.arms[0].holding, cup_before: cupBefore, cup_after: s.objects[0], attached: s.arms[0].attached };
  const seen = await settle(spectator, (v) => v.tick >= s.tick);
  result.spectator = { cup: seen.objects[0], holding: seen.arms[0].holding, tick_gap: Math.abs(seen.tick - s.tick) };

  // Pictures: first person (in the headset) and from outside, checked by pixels.
  await page.screenshot({ path: join(out, 'first_person.png') });
  await spectator.screenshot({ path: join(out, 'spectator.png') });
  result.pixels = {
    first_person_cup_red: await count(page, CUP_RED),
    spectator_robot: await spectator.evaluate(() => window.deimosRobotPixels()),
    spectator_cup_red: await count(spectator, CUP_RED),
    width: 960, height: 600,
  };
  result.hud = await page.evaluate(() => document.getElementById('hud').textContent);

  // Recording from inside the headset: a brief squeeze of the right grip does nothing, holding
  // it marks the moment; holding the left grip switches recording off. What is brief and what
  // is held is the page's own clock's, over the headset frames that saw the grip.
  const squeeze = (hand, v) => page.evaluate(({ hand, v }) => window.deimosXR.controllers[hand].updateButtonValue('squeeze', v), { hand, v });
  const gripSeen = (hand, down) => page.waitForFunction(({ hand, down }) => window.deimos.grips[hand].down === down,
    { hand, down }, { timeout: 120000 });
  const hold = async (hand, until, arg = null) => {  // squeezed until the page has done `until(arg)` (or 2 min)
    await squeeze(hand, 1);
    await gripSeen(hand, true);
    await page.waitForFunction(until, arg, { timeout: 120000 }).catch(() => {});
    await squeeze(hand, 0);
    await gripSeen(hand, false);
    return page.evaluate((hand) => window.deimos.grips[hand].heldMs, hand);
  };
  const marks = () => page.evaluate(() => window.deimos.marks);
  const recordingBefore = (await state(page)).recording;
  const briefMs = await hold('right', () => true);  // released as soon as a frame has seen it
  const marksAfterBrief = await marks();
  const heldMs = await hold('right', (n) => window.deimos.marks > n, marksAfterBrief);
  const marksAfterHold = await marks();
  const leftMs = await hold('left', () => window.deimos.state.recording === null);
  result.vr_recording = {
    before: recordingBefore, after: (await state(page)).recording, marks_after_brief: marksAfterBrief,
    marks_after_hold: marksAfterHold, brief_ms: briefMs, held_ms: heldMs, left_held_ms: leftMs,
    hud: await page.evaluate(() => document.getElementById('hud').textContent),
  };

  // A child in the PR2: the headset at 1.0 m and the left thumbstick pressed (recalibrate). The
  // robot is much larger than the person, so the stage is scaled to it: the view is rendered
  // from the robot's standing eye height, and the HUD says at what scale.
  await setPose('head', [0, 0, 1.0]);
  await page.waitForFunction(() => Math.abs((window.deimos.xrEye?.[2] ?? 0) - 1.0) < 0.05, null, { timeout: 60000 }).catch(() => {});
  const stick = (v) => page.evaluate((v) => window.deimosXR.controllers.left.updateButtonValue('thumbstick', v), v);
  await stick(1);
  const child = await settle(page, (s) => s.body.scale > 1.25);
  await stick(0);
  await page.waitForFunction((k) => Math.abs((window.deimos.xrEye?.[2] ?? 0) - k) < 0.05, child.body.scale, { timeout: 60000 }).catch(() => {});
  result.body_scale = { body: child.body, eye: await page.evaluate(() => window.deimos.xrEye),
    hud: await page.evaluate(() => document.getElementById('hud').textContent) };
  await page.screenshot({ path: join(out, 'first_person_child.png') });

  // The lobby: what rooms are made of, the rooms open, a room of one's own (a second person at
  // the same time), with a pseudonym given on the notice; the first room goes on meanwhile.
  const lobby = await context.newPage();
  lobby.on('pageerror', (e) => result.errors.push(`lobby: ${e.message}`));
  await lobby.goto(`${base}/lobby.html`);
  await lobby.waitForFunction(() => window.deimosLobby?.ready, null, { timeout: 30000 });
  await lobby.selectOption('#task', 'cup-to-island');
  await lobby.screenshot({ path: join(out, 'lobby.png') });
  const listed = await lobby.evaluate(() => window.deimosLobby.rooms.map((r) => r.id));
  const tasks = await lobby.evaluate(() => [...document.querySelectorAll('#task option')].map((o) => o.value));
  const mainTick = (await state(page)).tick;
  await Promise.all([lobby.waitForURL(/room=/, { timeout: 30000 }), lobby.click('#make')]);
  await lobby.waitForFunction(() => window.deimos?.ready && window.deimos.states > 20, null, { timeout: 60000 });
  await lobby.waitForSelector('#notice:not([hidden])', { timeout: 20000 });
  await lobby.fill('#notice-player', 'test-heron');
  await lobby.click('#notice-start');
  await lobby.waitForFunction(() => window.deimos.state.operator && window.deimos.state.input_seq > 0, null, { timeout: 30000 });
  await lobby.waitForFunction(() => window.deimos.state.recording !== null, null, { timeout: 30000 }).catch(() => {});
  await lobby.waitForFunction(() => document.getElementById('hud').textContent.includes(' in place'), null, { timeout: 30000 })
    .catch(() => {});
  const own = await state(lobby);
  result.lobby = {
    listed, tasks, url: lobby.url(),
    task: await lobby.evaluate(() => window.deimos.welcome.world.task.name),
    operator: own.operator, recording: own.recording, hud: await lobby.evaluate(() => document.getElementById('hud').textContent),
    main_went_on: (await settle(page, (v) => v.tick > mainTick + 90)).tick - mainTick,
    rooms: await (await fetch(`${base}/api/rooms`)).json(),
  };
  await lobby.close();
} catch (e) {
  result.errors.push(String(e?.stack || e));
} finally {
  await browser.close();
}
console.log(JSON.stringify(result));
