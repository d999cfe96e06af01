// The lobby (lobby.html): what rooms can be made of (the server's catalog: robot, world, task
// card), the rooms open now (drive a free one, watch any), and each task's leaderboard from the
// store. Everything comes from /api/rooms and /api/leaderboard; a room is made with POST /api/rooms.
import { withQuery } from './query';

const params = new URLSearchParams(location.search);
const token = params.get('token');
const withToken = (path: string, more = '') => withQuery(path, { token }, more);

interface TaskCard { name: string; title: string; text: string; objects: string[] }
interface Catalog { robots: { name: string }[]; worlds: { name: string; tasks: TaskCard[] }[] }
interface RoomRow {
  id: string; robot: string; world: string; task: { name: string; title: string };
  operator: boolean; spectators: number; closes_in: number | null;
}
interface Rooms { rooms: RoomRow[]; max_rooms: number; catalog: Catalog | null }
interface BoardRow { rank: number; player: string; seconds: number; detaches: number; collisions: number; drops: number }

// What the page shows, for tests and the console.
const lobby = {
  ready: false,
  rooms: [] as RoomRow[],
  boards: {} as Record<string, BoardRow[]>,
  error: '',
  refreshes: 0,
};
(window as unknown as { deimosLobby: typeof lobby }).deimosLobby = lobby;

const $ = <T extends HTMLElement>(id: string) => document.getElementById(id) as T;
const text = (s: string) => s.replace(/[&<>"']/g, (c) => `&#${c.charCodeAt(0)};`);
const time = (s: number) => `${Math.floor(s / 60)}:${String(Math.floor(s % 60)).padStart(2, '0')}`;
let catalog: Catalog | null = null;

function fillChoices() {
  if (!catalog) return;
  const robot = $<HTMLSelectElement>('robot'), world = $<HTMLSelectElement>('world'), task = $<HTMLSelectElement>('task');
  if (!robot.options.length) {
    robot.innerHTML = catalog.robots.map((r) => `<option>${text(r.name)}</option>`).join('');
    world.innerHTML = catalog.worlds.map((w) => `<option>${text(w.name)}</option>`).join('');
  }
  const tasks = catalog.worlds.find((w) => w.name === world.value)?.tasks ?? [];
  const chosen = task.value;
  task.innerHTML = tasks.map((t) => `<option value="${text(t.name)}">${text(t.title)}</option>`).join('');
  if (tasks.some((t) => t.name === chosen)) task.value = chosen;
  $('task-text').textContent = tasks.find((t) => t.name === task.value)?.text ?? '';
}

function showRooms(r: Rooms) {
  lobby.rooms = r.rooms;
  $('count').textContent = `(${r.rooms.length} of at most ${r.max_rooms})`;
  $('rooms').innerHTML = r.rooms.map((room) => {
    const watch = withToken('/', `${room.id === 'main' ? '' : `room=${encodeURIComponent(room.id)}&`}role=spectator`);
    // The main room is driven with the server's own link; a made room with the token its maker got.
    const drive = room.id === 'main' && !room.operator ? ` · <a href="${withToken('/')}">drive</a>` : '';
    const closes = room.closes_in === null ? '' : ` <span class="empty">(closes in ${Math.ceil(room.closes_in)} s)</span>`;
    return `<tr><td>${text(room.id)}</td><td>${text(room.task.title)}</td><td>${text(room.world)}</td>` +
      `<td>${room.operator ? 'someone' : '<span class="empty">free</span>'}</td><td class="num">${room.spectators}</td>` +
      `<td><a href="${watch}">watch</a>${drive}${closes}</td></tr>`;
  }).join('');
}

async function showBoards() {
  if (!catalog) return;
  const tasks = new Map<string, string>();
  for (const w of catalog.worlds) for (const t of w.tasks) tasks.set(t.name, t.title);
  const html: string[] = [];
  for (const [name, title] of tasks) {
    const reply = await fetch(withToken('/api/leaderboard', `task=${encodeURIComponent(name)}`));
    const board = reply.ok ? ((await reply.json()).rows as BoardRow[]) : [];
    lobby.boards[name] = board;
    html.push(`<h3>${text(title)}</h3>` + (board.length === 0 ? '<div class="empty">no success yet: be the first</div>' :
      '<table><thead><tr><th>#</th><th>name</th><th>time</th><th>detaches</th><th>collisions</th><th>drops</th></tr></thead><tbody>' +
      board.slice(0, 10).map((b) => `<tr><td>${b.rank}</td><td>${text(b.player || '(no name)')}</td><td class="num">${time(b.seconds)}</td>` +
        `<td class="num">${b.detaches}</td><td class="num">${b.collisions}</td><td class="num">${b.drops}</td></tr>`).join('') +
      '</tbody></table>'));
  }
  $('boards').innerHTML = html.join('');
}

async function refresh() {
  try {
    const reply = await fetch(withToken('/api/rooms'));
    if (!reply.ok) throw new Error((await reply.json().catch(() => ({ message: reply.statusText }))).message);
    const r = (await reply.json()) as Rooms;
    if (!catalog && r.catalog) {
      catalog = r.catalog;
      fillChoices();
    }
    showRooms(r);
    await showBoards();
    lobby.ready = true;
    lobby.refreshes += 1;
  } catch (e) {
    lobby.error = String((e as Error).message ?? e);
    $('error').textContent = lobby.error;
  }
}

$('world').addEventListener('change', fillChoices);
$('task').addEventListener('change', fillChoices);
$('make').addEventListener('click', async () => {
  $('error').textContent = '';
  const body = { robot: $<HTMLSelectElement>('robot').value, world: $<HTMLSelectElement>('world').value,
    task: $<HTMLSelectElement>('task').value };
  const reply = await fetch(withToken('/api/rooms'), { method: 'POST', headers: { 'content-type': 'application/json' },
    body: JSON.stringify(body) });
  const j = await reply.json();
  if (!reply.ok) {
    lobby.error = j.message;
    $('error').textContent = j.message;  // e.g. the server is full, and what to do
    return;
  }
  location.href = j.operator_url;  // the room's own token: only this browser drives it
});
void refresh();
setInterval(() => void refresh(), 3000);
