// The heads-up text: connection, each arm (attached, error, what it holds), joints near a
// limit, collisions, recording, and the controls. Pure (main.ts puts it on the page and, in the
// headset, on a panel), so that tests can check what a person reads.
import type { State, Welcome } from './protocol';
import { armVerdict } from './reach';

export interface HudStatus {
  connected: boolean;
  latencyMs: number;
  fps: number;
  welcome: Welcome | null;
  state: State | null;
  collisions: Set<string>;
  record: { available: boolean; on: boolean };
  inXR: boolean;
}

export function formatHud(status: HudStatus, role: string): string {
  const w = status.welcome, st = status.state;
  const lines = [`${status.connected ? 'connected' : 'connecting…'} · ${role} · ${isNaN(status.latencyMs) ? '–' : status.latencyMs.toFixed(0)} ms · ${status.fps.toFixed(0)} fps`];
  if (w && st && w.world.task && st.task) {
    const done = st.task.placed.filter((p) => p).length, of = st.task.placed.length;
    const clock = `${Math.floor(st.task.elapsed / 60)}:${String(Math.floor(st.task.elapsed % 60)).padStart(2, '0')}`;
    lines.push(st.task.done ? `${w.world.task.title}: done in ${clock}, judged by the simulation (on the lobby's leaderboard once you leave)`
      : `${w.world.task.title}: ${done} of ${of} in place · ${clock}`);
  }
  if (w && st) {
    if (st.arms.length === 1) {
      const other = st.arms[0].hand === 'left' ? 'right' : 'left';
      lines.push(`one arm, on your ${st.arms[0].hand} hand (${status.inXR ? (other === 'left' ? 'X' : 'A') + ' on the ' + other : (other === 'left' ? '1' : '2')} takes it to the ${other})`);
    }
    if (w.robot.base === 'fixed') lines.push('fixed base: the robot stays put; walking moves only you (and your hands out of its reach)');
    if (st.body.scale !== 1) lines.push(`the robot is ${st.body.scale.toFixed(2)}× your size: you see and reach at its scale`);
    st.arms.forEach((a, i) => lines.push(`${w.robot.arms[i].name}: ${armVerdict(a)} · ${(a.error * 100).toFixed(1)} cm` +
      `${a.holding ? ' · holding ' + a.holding : ''} · gripper ${(a.gripper * 100).toFixed(0)}%`));
    const near = w.robot.dofs.filter((d, i) => d.lower !== undefined && d.upper !== undefined &&
      (st.q[i] - d.lower! < 0.03 * (d.upper! - d.lower!) || d.upper! - st.q[i] < 0.03 * (d.upper! - d.lower!))).length;
    lines.push(`joints near a limit: ${near}${status.collisions.size ? ' · COLLISION: ' + [...status.collisions].join(', ') : ''}`);
    if (!st.operator) lines.push('no operator: the robot is frozen');
    const rs = st.recording_state;
    lines.push(st.recording ? `● recording episode ${st.recording}${rs === 'recording' ? '' : ' — ' + (rs === 'buffering'
      ? 'the database is away, frames are held' : rs === 'spilled' ? 'going on in a local file (see the server)' : rs)}`
      : !status.record.available ? 'not recording (--no-record)'
      : status.record.on ? 'recording on: an episode starts when you move'
      : `recording paused (${status.inXR ? 'hold the left grip' : 'P'} resumes)`);
    if (status.inXR && status.record.available) lines.push('hold left grip: recording on/off · right grip: mark');
  }
  if (role === 'operator' && !status.inXR) {
    lines.push('click to look · WASD walk · Q/E turn · 1/2 hand · IJKL UO or right-drag move it · G point down · Z/X roll · Shift+key fine step · left button/Space squeeze, F open · R reset · T view · P recording · N note');
  }
  return lines.join('\n');
}

