// The robot drawn between states: what a frame shows between two states, and how far behind.
import assert from 'node:assert/strict';
import { test } from 'node:test';
import { blend, Interpolator } from '../../src/interpolate';
import type { Moment } from '../../src/scene';

const near = (a: number[], b: number[], eps = 1e-9) =>
  assert.ok(a.every((v, i) => Math.abs(v - b[i]) < eps) && a.length === b.length, `${JSON.stringify(a)} != ${JSON.stringify(b)}`);

const moment = (x: number, q: number[], yaw = 0, attached = true): Moment => ({
  base: [x, 0, 0, 0, 0, Math.sin(yaw / 2), Math.cos(yaw / 2)],
  q,
  furniture_q: [0],
  objects: [[x, 1, 0, 0, 0, 0, 1]],
  arms: [{ attached, target: [x, 0, 1, 0, 0, 0, 1] }],
});

test('a frame between two states shows the moment between them, a state interval behind', () => {
  const it = new Interpolator();
  assert.equal(it.at(0), null, 'nothing before the first state');
  it.push(moment(0, [0, 1]), 1000);
  near(it.at(1005)!.q, [0, 1]);
  it.push(moment(0.1, [0.2, 0.8]), 1000 + 1000 / 90);
  const d = it.delay;
  assert.ok(Math.abs(d - 1000 / 90) < 1e-9, `delay ${d}`);
  // Half-way between the two states' arrivals, plus the delay.
  const m = it.at(1000 + 500 / 90 + d)!;
  near(m.q, [0.1, 0.9]);
  near(m.base.slice(0, 3), [0.05, 0, 0]);
  near(m.objects[0].slice(0, 3), [0.05, 1, 0]);
  // Never beyond the newest state, never before the one before it.
  near(it.at(5000)!.q, [0.2, 0.8]);
  near(it.at(0)!.q, [0, 1]);
});

test('rotations go the shorter way and stay unit quaternions; a wrapped joint is not swept round', () => {
  const out = moment(0, []);
  const a = moment(0, [3.1], 0.2), b = moment(0, [-3.1], 0.4);
  b.base = b.base.map((v, k) => (k >= 3 ? -v : v));  // the same rotation, the other sign
  const m = blend(a, b, 0.5, out);
  const yaw = 2 * Math.atan2(m.base[5], m.base[6]);
  assert.ok(Math.abs(Math.abs(yaw) - 0.3) < 1e-3, `yaw ${yaw}`);
  assert.ok(Math.abs(Math.hypot(...m.base.slice(3)) - 1) < 1e-12);
  assert.deepEqual(m.q, [-3.1], "the newer value, not a sweep through 0");
  // The arms (attached, target) are the newer state's.
  const c = blend(moment(0, [0]), moment(1, [0], 0, false), 0.5, out);
  assert.equal(c.arms[0].attached, false);
});

test('the delay follows the spacing of the states: 72 Hz states are drawn 13.9 ms behind', () => {
  const it = new Interpolator();
  for (let i = 0; i < 200; ++i) it.push(moment(i, [i]), (i * 1000) / 72);
  assert.ok(Math.abs(it.delay - 1000 / 72) < 0.05, `delay ${it.delay}`);
  // A long pause (the tab hidden) does not stretch it.
  it.push(moment(0, [0]), 200 * 1000 / 72 + 3000);
  assert.ok(it.delay < 15);
});

test('what it returns is its own: blending does not write into a state', () => {
  const it = new Interpolator();
  const a = moment(0, [0]), b = moment(1, [1]);
  it.push(a, 0);
  it.push(b, 10);
  it.at(12);
  near(a.objects[0], [0, 1, 0, 0, 0, 0, 1]);
  near(b.objects[0], [1, 1, 0, 0, 0, 0, 1]);
  near(b.base, [1, 0, 0, 0, 0, 0, 1]);
});
