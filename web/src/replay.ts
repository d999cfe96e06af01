// Replay of a recorded episode (replay.html?episode=N): the robot, the world and the objects as
// they were, a timeline to scrub, play/pause/speed, and plots of the joint trajectories, the arms'
// IK status and the events (uPlot). Everything comes from the server's /api/episodes.
import * as THREE from 'three';
import { OrbitControls } from 'three/examples/jsm/controls/OrbitControls.js';
import uPlot from 'uplot';
import { rosToThree, type PoseArray } from './frames';
import type { Episode, Frames, PickAndPlace, Welcome } from './protocol';
import { withQuery } from './query';
import { makeStage, Models } from './scene';

const params = new URLSearchParams(location.search);
const token = params.get('token');
const withToken = (path: string, more = '') => withQuery(path, { token }, more);

// The replay API's answers, typed from the protocol's schema (protocol.ts); the frames as the
// page keeps them: the columns of every page fetched, joined.
type FrameColumns = Pick<Frames, 'tick' | 't' | 'base' | 'q' | 'objects' | 'furniture_q' | 'arms'>;

// What the page shows, for tests and the console.
const replay = {
  ready: false,
  error: '',
  episode: null as Episode | null,
  frames: null as FrameColumns | null,
  index: 0,       // the frame shown
  playing: false,
  speed: 1,
  // Playback runs on the page's own clock: the episode time being played (continuous, not
  // snapped to frames), and how much page time and how many animation frames it has taken.
  playTime: 0,
  playClock: 0,
  playFrames: 0,
  plots: 0,       // uPlot charts drawn
  shownQ: [] as number[],  // the configuration the robot was last set to
  seek(t: number) { showTime(t); },
};
(window as unknown as { deimosReplay: typeof replay }).deimosReplay = replay;

const $ = <T extends HTMLElement>(id: string) => document.getElementById(id) as T;
const fail = (m: string) => {
  replay.error = m;
  $('status').textContent = m;
  $('status').classList.add('error');
};

// --- The scene. -------------------------------------------------------------------------------
const canvas = $<HTMLCanvasElement>('view');
const { renderer, scene } = makeStage(canvas);
const camera = new THREE.PerspectiveCamera(60, 1, 0.03, 60);
const orbit = new OrbitControls(camera, canvas);
let models: Models | null = null;

function resize() {
  const w = canvas.clientWidth, h = canvas.clientHeight;
  renderer.setSize(w, h, false);
  camera.aspect = w / Math.max(1, h);
  camera.updateProjectionMatrix();
}
window.addEventListener('resize', resize);

// --- Loading. ---------------------------------------------------------------------------------
async function getJson<T>(path: string, more = ''): Promise<T> {
  const r = await fetch(withToken(path, more));
  const body = await r.json();
  if (!r.ok) throw new Error(body.message ?? `${path}: HTTP ${r.status}`);
  return body as T;
}

async function load() {
  const id = Number(params.get('episode') ?? '');
  if (!Number.isInteger(id) || id <= 0) {
    const list = await getJson<Episode[]>('/api/episodes');
    $('status').textContent = list.length ? 'choose an episode:' : 'no episodes recorded yet';
    const ul = $('list');
    for (const e of list) {
      const li = document.createElement('li');
      li.innerHTML = `<a href="?episode=${e.id}${token ? '&token=' + encodeURIComponent(token) : ''}">episode ${e.id}</a> ` +
        `${e.task || '(no task)'}: ${(e.frames / e.rate).toFixed(1)} s, ${e.events} events${e.complete ? '' : ' (cut off)'}`;
      ul.appendChild(li);
    }
    return;
  }
  const episode = await getJson<Episode>(`/api/episodes/${id}`);
  replay.episode = episode;
  const welcome = await getJson<Welcome>('/api/welcome');
  const served = welcome.robot.dofs.map((d) => d.name);
  if (served.join() !== episode.dofs.join()) {
    throw new Error(`episode ${id} was recorded with another robot (${episode.robot}, ${episode.dofs.length} DOFs) than this server serves`);
  }
  if (welcome.world.objects.map((o) => o.name).join() !== episode.objects.join()) {
    throw new Error(`episode ${id} was recorded in another world (${episode.world}) than this server serves (${welcome.world.name})`);
  }
  // Frames in chunks (long episodes), with progress.
  const frames: FrameColumns = { tick: [], t: [], base: [], q: [], objects: [], furniture_q: [], arms: [] };
  for (let from = 0; ;) {  // pages of 5000, each after the last tick of the one before
    $('status').textContent = `loading episode ${id}: ${frames.tick.length} / ${episode.frames} frames`;
    const chunk = await getJson<Frames>(`/api/episodes/${id}/frames`, `from=${from}&limit=5000`);
    if (chunk.tick.length === 0) break;
    for (const k of Object.keys(frames) as (keyof FrameColumns)[]) (frames[k] as unknown[]).push(...(chunk[k] as unknown[]));
    from = chunk.tick[chunk.tick.length - 1] + 1;
  }
  replay.frames = frames;
  models = await Models.load(scene, welcome, episode.arms.length, (p) => withToken(p));
  // Look at where it all happened (the robot's path and the objects) from the side and above.
  const lo = [Infinity, Infinity], hi = [-Infinity, -Infinity];
  const grow = (p: PoseArray) => { for (const k of [0, 1]) { lo[k] = Math.min(lo[k], p[k]); hi[k] = Math.max(hi[k], p[k]); } };
  frames.base.forEach(grow);
  frames.objects.forEach((os) => os.forEach(grow));
  const cx = (lo[0] + hi[0]) / 2, cy = (lo[1] + hi[1]) / 2;
  const span = Math.max(1.5, hi[0] - lo[0], hi[1] - lo[1]);
  camera.position.copy(rosToThree(cx - 0.9 * span, cy - 1.3 * span, 0.9 + 0.9 * span));
  orbit.target.copy(rosToThree(cx, cy, 0.8));
  orbit.update();
  buildTimeline(episode, frames);
  buildPlots(episode, frames);
  $('title').textContent = `episode ${episode.id}: ${episode.task || '(no task)'} — ${episode.robot} in ${episode.world}, ` +
    `${(frames.t.length / episode.rate).toFixed(1)} s${episode.complete ? '' : ' (cut off)'}`;
  $('status').textContent = '';
  resize();
  showIndex(0);
  replay.ready = true;
}

// --- Showing a moment. ------------------------------------------------------------------------
function showIndex(i: number) {
  const f = replay.frames;
  if (!f || !models || f.t.length === 0) return;
  i = Math.max(0, Math.min(f.t.length - 1, Math.round(i)));
  replay.index = i;
  models.show({ base: f.base[i], q: f.q[i], furniture_q: f.furniture_q[i], objects: f.objects[i], arms: f.arms[i] });
  replay.shownQ = f.q[i];
  const slider = $<HTMLInputElement>('timeline');
  slider.value = String(i);
  const e = replay.episode!;
  const t = f.t[i];
  const arms = f.arms[i].map((a, k) => `${e.arms[k]}: ${a.attached ? 'attached' : 'DETACHED'} ${(a.error * 100).toFixed(1)} cm` +
    (a.holding >= 0 ? `, holding ${e.objects[a.holding]}` : '')).join(' · ');
  $('time').textContent = `${t.toFixed(2)} s  (tick ${f.tick[i]})  ${arms}`;
  for (const plot of plots) plot.setCursor({ left: plot.valToPos(t, 'x'), top: 10 });
  // The events up to now.
  const list = $('events');
  for (const li of Array.from(list.children) as HTMLElement[]) li.classList.toggle('past', Number(li.dataset.t) <= t + 1e-9);
}

function showTime(t: number) {
  const f = replay.frames;
  if (!f) return;
  let lo = 0, hi = f.t.length - 1;
  while (lo < hi) {
    const mid = (lo + hi) >> 1;
    if (f.t[mid] < t) lo = mid + 1; else hi = mid;
  }
  showIndex(lo);
}

function buildTimeline(e: Episode, f: FrameColumns) {
  const slider = $<HTMLInputElement>('timeline');
  slider.max = String(Math.max(0, f.t.length - 1));
  slider.addEventListener('input', () => { replay.playing = false; updatePlayButton(); showIndex(Number(slider.value)); });
  $('play').addEventListener('click', () => togglePlay());
  $<HTMLSelectElement>('speed').addEventListener('change', (ev) => { replay.speed = Number((ev.target as HTMLSelectElement).value); });
  window.addEventListener('keydown', (ev) => {
    if (ev.code === 'Space') { ev.preventDefault(); togglePlay(); }
    if (ev.code === 'ArrowRight') showIndex(replay.index + (ev.shiftKey ? 90 : 1));
    if (ev.code === 'ArrowLeft') showIndex(replay.index - (ev.shiftKey ? 90 : 1));
  });
  // The pick-and-places: what went where; a click jumps to the gripper starting to close.
  const picks = $('picks');
  for (const p of e.pick_and_places) {
    const li = document.createElement('li');
    const end = p.release_end >= 0 ? p.release_end : p.release;
    li.textContent = `${p.object}: ${p.from || '?'} → ${p.to || '(not set down)'}, ${p.gripper} gripper, ` +
      `${p.grasp_start.toFixed(2)}–${end.toFixed(2)} s`;
    li.addEventListener('click', () => { replay.playing = false; updatePlayButton(); showTime(p.grasp_start); });
    picks.appendChild(li);
  }
  const list = $('events');
  for (const ev of e.event_list) {
    const li = document.createElement('li');
    li.dataset.t = String(ev.t);
    li.textContent = `${ev.t.toFixed(2)}  ${ev.kind}  ${ev.subject}${ev.other ? ' / ' + ev.other : ''}`;
    li.addEventListener('click', () => { replay.playing = false; updatePlayButton(); showTime(ev.t); });
    list.appendChild(li);
  }
}

function togglePlay() {
  const f = replay.frames;
  if (!f) return;
  if (!replay.playing && replay.index >= f.t.length - 1) showIndex(0);
  replay.playing = !replay.playing;
  if (replay.playing) replay.playTime = f.t[replay.index];
  updatePlayButton();
}
function updatePlayButton() { $('play').textContent = replay.playing ? '❚❚ pause' : '▶ play'; }

// --- Plots. -----------------------------------------------------------------------------------
const plots: uPlot[] = [];
const palette = ['#2f7de1', '#e1562f', '#2fa84f', '#a02fe1', '#e1b12f', '#2fc6e1', '#7a7a7a', '#e12f8c', '#5a3d1e', '#1e5a4d'];

// The phases of each pick-and-place, shaded: grasping, picking up, carrying, placing, releasing.
const phaseColours = ['rgba(225, 86, 47, 0.16)', 'rgba(225, 177, 47, 0.16)', 'rgba(47, 168, 79, 0.10)',
  'rgba(47, 125, 225, 0.16)', 'rgba(160, 47, 225, 0.16)'];
function phases(p: PickAndPlace): [number, number][] {
  return [[p.grasp_start, p.grasp], [p.grasp, p.lift_off], [p.lift_off, p.place_start],
    [p.place_start, Math.max(p.release, p.set_down)], [p.release, p.release_end]];
}

// Vertical lines at the events (grasps and collisions stand out), over the shaded phases.
function eventLines(e: Episode): uPlot.Plugin {
  return {
    hooks: {
      draw: [(u: uPlot) => {
        const ctx = u.ctx;
        ctx.save();
        for (const p of e.pick_and_places) {
          phases(p).forEach(([a, b], k) => {
            if (a < 0 || b <= a) return;
            const x0 = u.valToPos(a, 'x', true), x1 = u.valToPos(b, 'x', true);
            ctx.fillStyle = phaseColours[k];
            ctx.fillRect(x0, u.bbox.top, x1 - x0, u.bbox.height);
          });
        }
        for (const ev of e.event_list) {
          const x = u.valToPos(ev.t, 'x', true);
          ctx.strokeStyle = ev.kind.startsWith('grasp') ? '#d12' : ev.kind.startsWith('collision') ? '#e90' : '#9aa';
          ctx.lineWidth = ev.kind.startsWith('grasp') ? 2 : 1;
          ctx.beginPath();
          ctx.moveTo(x, u.bbox.top);
          ctx.lineTo(x, u.bbox.top + u.bbox.height);
          ctx.stroke();
        }
        ctx.restore();
      }],
    },
  };
}

function addPlot(title: string, e: Episode, f: FrameColumns, series: { label: string; values: number[] }[], yLabel: string) {
  const holder = document.createElement('div');
  holder.className = 'plot';
  $('plots').appendChild(holder);
  const width = Math.max(320, $('plots').clientWidth - 8);
  const plot = new uPlot({
    title, width, height: 150,
    scales: { x: { time: false } },
    axes: [{ label: 's' }, { label: yLabel }],
    series: [{ label: 't' }, ...series.map((s, k) => ({ label: s.label, stroke: palette[k % palette.length], width: 1.2 }))],
    plugins: [eventLines(e)],
    cursor: { drag: { x: false, y: false } },
    hooks: { setCursor: [] },
  }, [f.t, ...series.map((s) => s.values)], holder);
  holder.addEventListener('click', () => {
    const left = plot.cursor.left ?? -1;
    if (left >= 0) { replay.playing = false; updatePlayButton(); showTime(plot.posToVal(left, 'x')); }
  });
  plots.push(plot);
  replay.plots = plots.length;
}

function buildPlots(e: Episode, f: FrameColumns) {
  // Joint trajectories: the DOFs that moved (a person moves a handful of the robot's 39).
  const moved = e.dofs.map((name, d) => {
    let lo = Infinity, hi = -Infinity;
    for (const q of f.q) { lo = Math.min(lo, q[d]); hi = Math.max(hi, q[d]); }
    return { name, d, range: hi - lo };
  }).filter((m) => m.range > 1e-3 && !/finger|gripper_joint|l_gripper_l|r_gripper_l/.test(m.name))
    .sort((a, b) => b.range - a.range).slice(0, 10);
  addPlot('joint positions (the 10 that moved most)', e, f,
    moved.map((m) => ({ label: m.name, values: f.q.map((q) => q[m.d]) })), 'rad / m');
  // IK status per arm: position error, attached, gripper closure.
  addPlot('arms: IK error and gripper', e, f, e.arms.flatMap((arm, a) => [
    { label: `${arm} error (cm)`, values: f.arms.map((x) => x[a].error * 100) },
    { label: `${arm} attached`, values: f.arms.map((x) => (x[a].attached ? 1 : 0)) },
    { label: `${arm} gripper`, values: f.arms.map((x) => x[a].gripper) },
  ]), 'cm / 0..1');
  // Objects: their height, where lifts and placements show.
  addPlot('objects: height', e, f, e.objects.map((o, k) => ({ label: o, values: f.objects.map((p) => p[k][2]) })), 'm');
}

// --- The loop. --------------------------------------------------------------------------------
let last = performance.now();
renderer.setAnimationLoop(() => {
  const now = performance.now();
  const dt = Math.min(0.1, (now - last) / 1000);
  last = now;
  const f = replay.frames;
  if (replay.playing && f && replay.episode) {
    replay.playClock += dt;
    replay.playFrames += 1;
    replay.playTime += dt * replay.speed;
    const t = replay.playTime;
    if (t >= f.t[f.t.length - 1]) {
      showIndex(f.t.length - 1);
      replay.playing = false;
      updatePlayButton();
    } else {
      showTime(t);
    }
  }
  renderer.render(scene, camera);
});

load().catch((e: Error) => fail(e.message));
