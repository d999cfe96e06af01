// What a person reads on the heads-up display.
import assert from 'node:assert/strict';
import { test } from 'node:test';
import { formatHud, type HudStatus } from '../../src/hud';
import type { State, Welcome } from '../../src/protocol';

const welcome: Welcome = {
  type: 'welcome', protocol: 1, role: 'operator', rate: 90,
  robot: { name: 'pr2', glb: '/robot.glb', dofs: [{ name: 'torso', lower: 0, upper: 0.33 }, { name: 'pan' }],
           arms: [{ name: 'right', hand: 'right', tip: 'r_wrist_roll_link' }], eye_link: 'head', base: 'mobile' },
  world: { name: 'kitchen', glb: '/world.glb', objects: [{ name: 'cup', glb: '/objects/cup.glb' }], dofs: [],
           task: { name: 'breakfast', title: 'breakfast', text: '', places: [{ object: 'cup', pose: [-1.3, 0, 0.92, 0, 0, 0, 1], upright: true }] } },
  stage: { p: [0, 0, 0], yaw: 0 },
};
const state: State = {
  type: 'state', tick: 10, t: 0.1, input_seq: 3, operator: true, recording: 4, recording_state: 'buffering', task: null,
  base: [0, 0, 0, 0, 0, 0, 1], body: { scale: 1, centre: [0, 0] }, q: [0.33, 0], furniture_q: [], objects: [[1, 0, 1, 0, 0, 0, 1]],
  arms: [{ attached: false, reason: 'beyond_reach', resting: false, hand: 'right', error: 0.123, target: [0, 0, 0, 0, 0, 0, 1], gripper: 0.5, holding: 'cup' }], events: [],
};
const base: HudStatus = { connected: true, latencyMs: 12.4, fps: 60, welcome, state, collisions: new Set(['base_link/island']),
                          record: { available: true, on: true }, inXR: false };

test('an arm that cannot reach says so and why, with its error, what it holds and its gripper', () => {
  const text = formatHud(base, 'operator');
  assert.match(text, /^connected · operator · 12 ms · 60 fps/);
  assert.match(text, /right: DETACHED \(beyond its reach\) · 12\.3 cm · holding cup · gripper 50%/);
  const refolding = { ...state, arms: [{ ...state.arms[0], reason: 'refolding' }] };
  assert.match(formatHud({ ...base, state: refolding }, 'operator'), /right: DETACHED \(refolding to reach you\)/);
  const behind = { ...state, arms: [{ ...state.arms[0], reason: 'too_fast' }] };
  assert.match(formatHud({ ...base, state: behind }, 'operator'), /right: DETACHED \(your hand is faster than its joints\)/);
});

test('an arm attached at the nearest pose it can take says so; on the hand it is just attached', () => {
  const near = { ...state, arms: [{ ...state.arms[0], attached: true, reason: null, error: 0.12 }] };
  assert.match(formatHud({ ...base, state: near }, 'operator'), /right: attached, as near as it can · 12\.0 cm/);
  const on = { ...state, arms: [{ ...state.arms[0], attached: true, reason: null, error: 0.004 }] };
  assert.match(formatHud({ ...base, state: on }, 'operator'), /right: attached · 0\.4 cm/);
  const resting = { ...state, arms: [{ ...state.arms[0], attached: true, reason: null, error: 0.25, resting: true }] };
  assert.match(formatHud({ ...base, state: resting }, 'operator'), /right: attached, at rest · 25\.0 cm/);
});

test('joints at a limit and collisions are counted and named', () => {
  assert.match(formatHud(base, 'operator'), /joints near a limit: 1 · COLLISION: base_link\/island/);
});

test('the recording line says what the database is doing', () => {
  assert.match(formatHud(base, 'operator'), /● recording episode 4 — the database is away, frames are held/);
  const paused = formatHud({ ...base, state: { ...state, recording: null, recording_state: 'paused' }, record: { available: true, on: false }, inXR: true }, 'operator');
  assert.match(paused, /recording paused \(hold the left grip resumes\)/);
  assert.doesNotMatch(paused, /WASD/, 'no desk controls in the headset');
});

test('the task line: how many objects are in place and the time, then the verdict of the simulation', () => {
  const going = formatHud({ ...base, state: { ...state, task: { elapsed: 83.4, done: false, placed: [false, true, false] } } }, 'operator');
  assert.match(going, /^breakfast: 1 of 3 in place · 1:23$/m);
  const done = formatHud({ ...base, state: { ...state, task: { elapsed: 125, done: true, placed: [true, true, true] } } }, 'operator');
  assert.match(done, /^breakfast: done in 2:05, judged by the simulation \(on the lobby.s leaderboard once you leave\)$/m);
  assert.doesNotMatch(formatHud(base, 'operator'), /breakfast/, 'no attempt yet (nobody drives): no line');
});

test('a fixed base says that walking moves only the person', () => {
  assert.doesNotMatch(formatHud(base, 'operator'), /fixed base/);
  const fixed = { ...welcome, robot: { ...welcome.robot, base: 'fixed' as const } };
  assert.match(formatHud({ ...base, welcome: fixed }, 'operator'), /^fixed base: the robot stays put; walking moves only you/m);
});

test('one arm: the HUD says which hand drives it and how the other takes it', () => {
  assert.match(formatHud(base, 'operator'), /^one arm, on your right hand \(1 takes it to the left\)$/m);
  const left = { ...state, arms: [{ ...state.arms[0], hand: 'left' as const }] };
  assert.match(formatHud({ ...base, state: left, inXR: true }, 'operator'), /^one arm, on your left hand \(A on the right takes it to the right\)$/m);
  const two = { ...state, arms: [state.arms[0], { ...state.arms[0], hand: 'left' as const }] };
  const twoArms = { ...welcome, robot: { ...welcome.robot, arms: [welcome.robot.arms[0], { name: 'left', hand: 'left', tip: 'l_wrist_roll_link' }] } };
  assert.doesNotMatch(formatHud({ ...base, welcome: twoArms, state: two }, 'operator'), /one arm/);
});

test('a robot much smaller or larger than the person: the HUD says at what scale they see and reach', () => {
  assert.doesNotMatch(formatHud(base, 'operator'), /your size/);
  const small = { ...state, body: { scale: 0.72, centre: [0.1, 0] as [number, number] } };
  assert.match(formatHud({ ...base, state: small }, 'operator'), /^the robot is 0\.72× your size: you see and reach at its scale$/m);
});
