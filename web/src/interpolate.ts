// The robot and the world drawn between the server's states: states come at the tick rate
// (90 Hz), displays run at 72-120 Hz, so each frame shows the moment `delay` ms ago,
// interpolated between the two states around it. The delay follows the states' spacing as it
// arrives (an average of the gaps, within 4 .. 50 ms): what smooth motion costs is about one
// state interval, and a frame never waits for a state that has not come (it holds the newest).
import type { Moment } from './scene';
import type { PoseArray } from './frames';

interface Timed { at: number; m: Moment }

export class Interpolator {
  private prev: Timed | null = null;
  private last: Timed | null = null;
  private gap = 1000 / 90;  // ms, the states' average spacing
  private readonly out: Moment = { base: [0, 0, 0, 0, 0, 0, 1], q: [], furniture_q: [], objects: [], arms: [] };

  /** A state arrived at `at` (ms, the page's clock). */
  push(m: Moment, at: number) {
    if (this.last) {
      const g = at - this.last.at;
      if (g > 0 && g < 200) this.gap += 0.1 * (g - this.gap);
    }
    this.prev = this.last;
    this.last = { at, m };
  }

  /** How far behind the newest state a frame is drawn, ms. */
  get delay(): number { return Math.min(50, Math.max(4, this.gap)); }

  /** The moment to draw at `now` (ms), or null before the first state. */
  at(now: number): Moment | null {
    if (!this.last) return null;
    if (!this.prev) return this.last.m;
    const t = now - this.delay;
    const span = this.last.at - this.prev.at;
    const s = span > 0 ? Math.min(1, Math.max(0, (t - this.prev.at) / span)) : 1;
    return blend(this.prev.m, this.last.m, s, this.out);
  }
}

/** a + s (b - a), written into `out` (reused): positions and joints linearly, rotations along
 *  the shorter arc; a joint that jumps by more than half a turn (a wrapped angle) and the arms'
 *  flags and targets take b's values. */
export function blend(a: Moment, b: Moment, s: number, out: Moment): Moment {
  out.base = pose(a.base, b.base, s, out.base);
  out.q = joints(a.q, b.q, s, out.q);
  out.furniture_q = joints(a.furniture_q, b.furniture_q, s, out.furniture_q);
  out.objects.length = b.objects.length;
  for (let i = 0; i < b.objects.length; ++i) {
    const o = (out.objects[i] ??= [0, 0, 0, 0, 0, 0, 1]);
    pose(a.objects[i] ?? b.objects[i], b.objects[i], s, o);
  }
  out.arms = b.arms;
  return out;
}

function joints(a: number[], b: number[], s: number, out: number[]): number[] {
  out.length = b.length;
  for (let i = 0; i < b.length; ++i) {
    const d = b[i] - (a[i] ?? b[i]);
    out[i] = Math.abs(d) > Math.PI ? b[i] : b[i] - (1 - s) * d;
  }
  return out;
}

function pose(a: PoseArray, b: PoseArray, s: number, out: PoseArray): PoseArray {
  for (let k = 0; k < 3; ++k) out[k] = a[k] + s * (b[k] - a[k]);
  // Quaternions [x, y, z, w]: normalized linear interpolation along the shorter arc (the two
  // states are a tick apart, so nlerp and slerp differ by far less than a pixel).
  let dot = 0;
  for (let k = 3; k < 7; ++k) dot += a[k] * b[k];
  const sign = dot < 0 ? -1 : 1;
  let n = 0;
  for (let k = 3; k < 7; ++k) {
    out[k] = (1 - s) * a[k] + s * sign * b[k];
    n += out[k] * out[k];
  }
  n = Math.sqrt(n) || 1;
  for (let k = 3; k < 7; ++k) out[k] /= n;
  return out;
}
