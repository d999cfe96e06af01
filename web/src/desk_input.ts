// The person at a desk: keyboard and mouse become the same input a headset sends. Pure state and
// a pure step (the DOM listeners that fill them are in main.ts), so that tests can drive it.
import { stagePose } from './frames';
import type { Hand, InputMessage } from './protocol';

// The person's feet, heading and eyes in the stage (ROS frame, relative to where the robot
// starts), and each hand in the body frame (x forward, y left, z up).
export interface Desk {
  x: number; y: number; yaw: number; pitch: number; eye: number;
  hands: { x: number; y: number; z: number; trigger: number }[];
  selected: 0 | 1;  // the hand the keys and the mouse move: 0 left, 1 right
  reset: boolean; calibrate: boolean;  // one-frame commands
}

export function newDesk(): Desk {
  return {
    x: 0, y: 0, yaw: 0, pitch: 0.35, eye: 1.64,
    hands: [{ x: 0.6, y: 0.25, z: 1.0, trigger: 0 }, { x: 0.6, y: -0.25, z: 1.0, trigger: 0 }],  // within the PR2's reach
    selected: 1,
    reset: false, calibrate: false,
  };
}

export const WALK_SPEED = 0.8;  // m/s (W/S, A/D)
export const TURN_SPEED = 1.2;  // rad/s (Q/E)
export const HAND_SPEED = 0.3;  // m/s (I/K, J/L, U/O; PageUp/PageDown for the eyes)

// One frame of `dt` s with `keys` (KeyboardEvent.code) held: moves the person and the selected
// hand, and returns the input message at time `t` (s). The one-frame commands are sent once.
export function deskStep(desk: Desk, keys: ReadonlySet<string>, dt: number, t: number): InputMessage {
  const held = (code: string) => (keys.has(code) ? 1 : 0);
  const walk = WALK_SPEED * dt, turn = TURN_SPEED * dt, move = HAND_SPEED * dt;
  const fwd = held('KeyW') - held('KeyS');
  const side = held('KeyA') - held('KeyD');
  desk.x += walk * (fwd * Math.cos(desk.yaw) - side * Math.sin(desk.yaw));
  desk.y += walk * (fwd * Math.sin(desk.yaw) + side * Math.cos(desk.yaw));
  desk.yaw += turn * (held('KeyQ') - held('KeyE'));
  desk.eye = Math.max(0.9, Math.min(1.9, desk.eye + move * (held('PageUp') - held('PageDown'))));
  const h = desk.hands[desk.selected];
  h.x += move * (held('KeyI') - held('KeyK'));
  h.y += move * (held('KeyJ') - held('KeyL'));
  h.z += move * (held('KeyU') - held('KeyO'));
  if (keys.has('Space')) h.trigger = 1;
  if (keys.has('KeyF')) h.trigger = 0;
  const c = Math.cos(desk.yaw), s = Math.sin(desk.yaw);
  const hand = (i: 0 | 1): Hand => {
    const hh = desk.hands[i];
    return { ...stagePose(desk.x + c * hh.x - s * hh.y, desk.y + s * hh.x + c * hh.y, hh.z, desk.yaw), trigger: hh.trigger };
  };
  const message: InputMessage = {
    type: 'input', t,
    head: stagePose(desk.x, desk.y, desk.eye, desk.yaw, desk.pitch),
    hands: [hand(0), hand(1)],
    reset_arms: desk.reset, calibrate: desk.calibrate,
  };
  desk.reset = desk.calibrate = false;
  return message;
}
