// The desktop and headset input code: what a key, a mouse or a controller becomes on the wire.
import assert from 'node:assert/strict';
import { test } from 'node:test';
import { deskNudge, deskPointDown, deskStep, newDesk, NUDGE_HAND, NUDGE_WALK, WALK_SPEED } from '../../src/desk_input';
import * as THREE from 'three';
import { Edge, GripHold, handFromController } from '../../src/xr_input';

test('W walks forward along the heading, one second at the walking speed', () => {
  const desk = newDesk();
  desk.yaw = Math.PI / 2;  // facing the stage's +y
  for (let i = 0; i < 90; ++i) deskStep(desk, new Set(['KeyW']), 1 / 90, i / 90);
  assert.ok(Math.abs(desk.x) < 1e-9);
  assert.ok(Math.abs(desk.y - WALK_SPEED) < 1e-9, `y = ${desk.y}`);
});

test('the selected hand moves and closes; the message carries both hands in the stage', () => {
  const desk = newDesk();
  desk.selected = 0;
  const m = deskStep(desk, new Set(['KeyI', 'Space']), 0.5, 1.25);
  assert.equal(m.type, 'input');
  assert.equal(m.t, 1.25);
  assert.equal(m.hands![0]!.trigger, 1, 'Space closes the selected (left) gripper');
  assert.equal(m.hands![1]!.trigger, 0);
  assert.ok(Math.abs((m.hands![0]!.p as number[])[0] - (0.6 + 0.15)) < 1e-9, 'I pushes the hand forward');
  assert.deepEqual(m.head!.p, [0, 0, 1.64]);
});

test('Shift+key steps by a fixed amount per press, whatever the frame rate; other keys are not steps', () => {
  const desk = newDesk();
  desk.yaw = Math.PI / 2;
  for (let i = 0; i < 3; ++i) assert.equal(deskNudge(desk, 'KeyW'), true);
  assert.ok(Math.abs(desk.y - 3 * NUDGE_WALK) < 1e-12 && Math.abs(desk.x) < 1e-12, `${desk.x}, ${desk.y}`);
  deskNudge(desk, 'KeyO');
  assert.ok(Math.abs(desk.hands[1]!.z - (1.0 - NUDGE_HAND)) < 1e-12, 'the selected (right) hand goes down');
  assert.equal(desk.hands[0]!.z, 1.0);
  assert.equal(deskNudge(desk, 'KeyP'), false);
  assert.equal(deskNudge(desk, 'Space'), false);
});

test('G points the selected gripper down, fingers closing along the heading, and back', () => {
  const desk = newDesk();
  const axis = (m: ReturnType<typeof deskStep>, v: THREE.Vector3) => {
    const q = m.hands![1]!.q as number[];
    return v.applyQuaternion(new THREE.Quaternion(q[0], q[1], q[2], q[3]));
  };
  const close = (a: THREE.Vector3, b: number[]) => a.distanceTo(new THREE.Vector3(...b)) < 1e-9;
  assert.ok(close(axis(deskStep(desk, new Set(), 0.01, 0), new THREE.Vector3(1, 0, 0)), [1, 0, 0]), 'forward at first');
  deskPointDown(desk);
  const down = deskStep(desk, new Set(), 0.01, 0);
  assert.ok(close(axis(down, new THREE.Vector3(1, 0, 0)), [0, 0, -1]), 'the gripper points down');
  assert.ok(close(axis(down, new THREE.Vector3(0, 1, 0)), [1, 0, 0]), 'its fingers close along the heading');
  deskStep(desk, new Set(['KeyX']), 0.5, 0.01);
  assert.ok(Math.abs(desk.hands[1]!.roll - (Math.PI / 2 + 0.6)) < 1e-9, 'X rolls it');
  deskPointDown(desk);
  assert.ok(close(axis(deskStep(desk, new Set(), 0.01, 0), new THREE.Vector3(1, 0, 0)), [1, 0, 0]), 'forward again');
});

test('reset and calibrate are sent for one frame only', () => {
  const desk = newDesk();
  desk.reset = desk.calibrate = true;
  const first = deskStep(desk, new Set(), 1 / 90, 0);
  const second = deskStep(desk, new Set(), 1 / 90, 1 / 90);
  assert.equal(first.reset_arms, true);
  assert.equal(first.calibrate, true);
  assert.equal(second.reset_arms, false);
  assert.equal(second.calibrate, false);
});

test('a controller becomes a hand: trigger, grip, buttons, and the stick with forward positive', () => {
  const buttons = [{ value: 0.7, pressed: true }, { value: 0.2, pressed: false }, undefined, { value: 1, pressed: true },
                   { value: 1, pressed: true }, { value: 0, pressed: false }];
  const h = handFromController({ x: 0, y: 1, z: -0.4 }, { x: 0, y: 0, z: 0, w: 1 }, buttons, [0, 0, 2, -0.5]);
  assert.equal(h.trigger, 0.7);
  assert.equal(h.grip, 0.2);
  assert.deepEqual(h.stick, [1, 0.5], 'clamped to -1..1; WebXR pushes forward as -y');
  assert.equal(h.a, true);
  assert.equal(h.b, false);
  assert.equal(h.stick_press, true);
  assert.ok(Math.abs((h.p as number[])[0] - 0.4) < 1e-9 && Math.abs((h.p as number[])[2] - 1) < 1e-9);
});

test('a press is one command, however long it is held', () => {
  const e = new Edge();
  assert.deepEqual([false, true, true, true, false, true].map((d) => e.rose(d)), [false, true, false, false, false, true]);
});

test('a grip held for a second fires once; a short squeeze never does', () => {
  const g = new GripHold(1000);
  const fired: number[] = [];
  for (let t = 0; t <= 300; t += 11) if (g.update(1, t)) fired.push(t);   // a 0.3 s squeeze
  assert.ok(g.down);
  assert.equal(g.heldMs, null, 'no hold has ended yet');
  g.update(0, 311);
  assert.ok(!g.down);
  assert.equal(g.heldMs, 297, 'from the first to the last update that saw it squeezed');
  for (let t = 400; t <= 2000; t += 11) if (g.update(0.9, t)) fired.push(t);  // a 1.6 s hold
  assert.equal(fired.length, 1);
  assert.ok(fired[0] >= 1400 && fired[0] < 1411, `fired at ${fired[0]}`);
  g.update(0.1, 2011);
  let again = false;
  for (let t = 2100; t <= 3200; t += 11) again = g.update(1, t) || again;
  assert.ok(again, 'released and held again: fires again');
});

test('at the desk, picking the hand that does not drive the one arm presses its A for one frame', () => {
  const desk = newDesk();
  desk.selected = 0;
  desk.take = true;
  const first = deskStep(desk, new Set(), 1 / 90, 0);
  assert.equal(first.hands![0]!.a, true);
  assert.equal(first.hands![1]!.a, undefined);
  assert.equal(deskStep(desk, new Set(), 1 / 90, 1 / 90).hands![0]!.a, undefined, 'one frame only');
});
