// The person in a headset: a controller's grip pose and gamepad become a hand of the input
// message; grips held for a second and thumbstick presses become one-time commands. Pure, so
// that tests can drive it without a headset (main.ts reads the WebXR frame).
import { xrToStage } from './frames';
import type { Hand } from './protocol';

type Point = { x: number; y: number; z: number };
type Orientation = Point & { w: number };
type Button = { value: number; pressed: boolean } | undefined;

// A controller as the protocol's hand: its grip pose (WebXR local-floor) in the stage, the trigger
// (button 0), the grip (1), the thumbstick (axes 2, 3; forward is -y in WebXR, +y here), A/X (4),
// B/Y (5) and the stick's press (3) of the xr-standard gamepad mapping.
export function handFromController(position: Point, orientation: Orientation, buttons: readonly Button[],
                                   axes: readonly number[]): Hand {
  const clamp = (v: number) => Math.max(-1, Math.min(1, v));
  return {
    ...xrToStage(position as DOMPointReadOnly, orientation as DOMPointReadOnly),
    trigger: buttons[0]?.value ?? 0, grip: buttons[1]?.value ?? 0,
    stick: [clamp(axes[2] ?? 0), clamp(-(axes[3] ?? 0))],
    a: buttons[4]?.pressed ?? false, b: buttons[5]?.pressed ?? false, stick_press: buttons[3]?.pressed ?? false,
  };
}

// A press becomes one command: true on the frame it goes down, not while it is held.
export class Edge {
  private was = false;
  rose(down: boolean): boolean {
    const rose = down && !this.was;
    this.was = down;
    return rose;
  }
}

// A grip button held for `holdMs`: fires once per hold (the grips move nothing, so a squeeze
// while grasping, as people do in VR, does no harm unless held). `value` 0..1, `now` in ms.
// `down`: squeezed in the last update; `heldMs`: how long the last hold that ended lasted, from
// the first to the last update that saw it squeezed (it fired if and only if that is holdMs or
// more; for tests).
export class GripHold {
  private since: number | 'done' | null = null;
  private start = 0;
  private last = 0;
  heldMs: number | null = null;
  constructor(private readonly holdMs = 1000, private readonly threshold = 0.8) {}
  get down(): boolean { return this.since !== null; }
  update(value: number, now: number): boolean {
    if (value < this.threshold) {
      if (this.since !== null) this.heldMs = this.last - this.start;
      this.since = null;
      return false;
    }
    if (this.since === null) this.since = this.start = now;
    this.last = now;
    if (typeof this.since !== 'number' || now - this.since < this.holdMs) return false;
    this.since = 'done';
    return true;
  }
}
