// The person at a desk: keyboard and mouse become the same input a headset sends. Pure state and
// a pure step (the DOM listeners that fill them are in main.ts), so that tests can drive it.
import { stagePose } from './frames';
import type { Hand, InputMessage } from './protocol';

// The person's feet, heading and eyes in the stage (ROS frame, relative to where the robot
// starts), and each hand in the body frame (x forward, y left, z up).
export interface Desk {
  x: number; y: number; yaw: number; pitch: number; eye: number;
  // A hand: its tool point in the body frame, whether the gripper points down (a grasp from
  // above; G) or forward, its roll about where it points (Z/X), and its trigger.
  hands: { x: number; y: number; z: number; down: boolean; roll: number; trigger: number }[];
  selected: 0 | 1;  // the hand the keys and the mouse move: 0 left, 1 right
  reset: boolean; calibrate: boolean;  // one-frame commands
  take: boolean;  // one frame: the selected hand takes the robot's one arm (A pressed on it)
}

export function newDesk(): Desk {
  return {
    x: 0, y: 0, yaw: 0, pitch: 0.35, eye: 1.64,
    hands: [hand(0.25), hand(-0.25)],  // within the PR2's reach
    selected: 1,
    reset: false, calibrate: false, take: false,
  };
}

function hand(y: number) {
  return { x: 0.6, y, z: 1.0, down: false, roll: 0, trigger: 0 };
}

export const WALK_SPEED = 0.8;  // m/s (W/S, A/D)
export const TURN_SPEED = 1.2;  // rad/s (Q/E)
export const HAND_SPEED = 0.3;  // m/s (I/K, J/L, U/O; PageUp/PageDown for the eyes)
export const ROLL_SPEED = 1.2;  // rad/s (Z/X)
// Shift with a key moves by one step per key press (and per auto-repeat) instead of per frame:
// the fine positioning a grasp needs, the same on a fast machine and a slow one.
export const NUDGE_HAND = 0.005;  // m
export const NUDGE_WALK = 0.01;  // m
export const NUDGE_TURN = Math.PI / 180;  // rad (also the roll)
// Pointing down, the gripper's fingers close along the person's forward direction (the PR2's
// rim grasp of a cup or a bowl); Z/X roll it from there.
export const DOWN_ROLL = Math.PI / 2;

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
  h.roll += ROLL_SPEED * dt * (held('KeyX') - held('KeyZ'));
  if (keys.has('Space')) h.trigger = 1;
  if (keys.has('KeyF')) h.trigger = 0;
  const c = Math.cos(desk.yaw), s = Math.sin(desk.yaw);
  const hand = (i: 0 | 1): Hand => {
    const hh = desk.hands[i];
    const pose = stagePose(desk.x + c * hh.x - s * hh.y, desk.y + s * hh.x + c * hh.y, hh.z, desk.yaw, hh.down ? Math.PI / 2 : 0, hh.roll);
    return { ...pose, trigger: hh.trigger, ...(desk.take && i === desk.selected ? { a: true } : {}) };
  };
  const message: InputMessage = {
    type: 'input', t,
    head: stagePose(desk.x, desk.y, desk.eye, desk.yaw, desk.pitch),
    hands: [hand(0), hand(1)],
    reset_arms: desk.reset, calibrate: desk.calibrate,
  };
  desk.reset = desk.calibrate = desk.take = false;
  return message;
}

// One Shift+key press (`code`, KeyboardEvent.code): the step it moves, or false for a key that
// moves nothing. G (with or without Shift) turns the selected gripper down or forward.
export function deskNudge(desk: Desk, code: string): boolean {
  const h = desk.hands[desk.selected];
  const c = Math.cos(desk.yaw), s = Math.sin(desk.yaw);
  const walk = (fwd: number, side: number) => {
    desk.x += NUDGE_WALK * (fwd * c - side * s);
    desk.y += NUDGE_WALK * (fwd * s + side * c);
  };
  switch (code) {
    case 'KeyW': walk(1, 0); break;
    case 'KeyS': walk(-1, 0); break;
    case 'KeyA': walk(0, 1); break;
    case 'KeyD': walk(0, -1); break;
    case 'KeyQ': desk.yaw += NUDGE_TURN; break;
    case 'KeyE': desk.yaw -= NUDGE_TURN; break;
    case 'KeyI': h.x += NUDGE_HAND; break;
    case 'KeyK': h.x -= NUDGE_HAND; break;
    case 'KeyJ': h.y += NUDGE_HAND; break;
    case 'KeyL': h.y -= NUDGE_HAND; break;
    case 'KeyU': h.z += NUDGE_HAND; break;
    case 'KeyO': h.z -= NUDGE_HAND; break;
    case 'KeyX': h.roll += NUDGE_TURN; break;
    case 'KeyZ': h.roll -= NUDGE_TURN; break;
    default: return false;
  }
  return true;
}

/** G: the selected gripper points down (fingers closing along the forward direction) or forward again. */
export function deskPointDown(desk: Desk) {
  const h = desk.hands[desk.selected];
  h.down = !h.down;
  h.roll = h.down ? DOWN_ROLL : 0;
}
