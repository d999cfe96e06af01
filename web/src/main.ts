// The Deimos web client: renders what the server says (robot, world, objects) and sends what the
// person does — from a WebXR headset and its controllers, or from keyboard and mouse.
// The server is the authority; nothing here decides the robot's state.
import * as THREE from 'three';
import { OrbitControls } from 'three/examples/jsm/controls/OrbitControls.js';
import { Reflector } from 'three/examples/jsm/objects/Reflector.js';
import { rosToThree, stageInWorld, threeToRos, xrToStage, type PoseArray } from './frames';
import { Connection } from './connection';
import { deskNudge, deskPointDown, deskStep, newDesk } from './desk_input';
import { formatHud } from './hud';
import { Interpolator } from './interpolate';
import type { Event, Hand, InputMessage, ServerMessage, State, Welcome } from './protocol';
import type { Rig } from './robot_rig';
import { withQuery } from './query';
import { makeStage, Models, type Moment } from './scene';
import { Edge, GripHold, handFromController } from './xr_input';

const params = new URLSearchParams(location.search);
const role = params.get('role') === 'spectator' ? 'spectator' : 'operator';
const token = params.get('token');
const room = params.get('room');  // a room of the server's (the lobby); none: its main room
/** A path of the server's with what it needs to know: the room, the token. */
const withRoom = (path: string, more = '') => withQuery(path, { room, token }, more);
if (params.has('emulate')) await import('./emulate');

// --- What the server said: its messages' types come from the protocol's schema (protocol.ts). ---
const status = {
  connected: false,
  welcome: null as Welcome | null,
  state: null as State | null,
  states: 0,
  errors: [] as string[],
  latencyMs: NaN,
  fps: 0,
  ready: false,  // every model loaded
  collisions: new Set<string>(),
  inXR: false,
  view: 'first' as 'first' | 'third',
  xrGrip: {} as Record<string, { p: number[]; q: number[] }>,  // the last grip poses (local-floor), for tests
  xrEye: null as number[] | null,  // where the headset's view was last rendered from (ROS world), for tests
  record: { available: false, on: false },  // the server's recording switch, as its states say (P or a held left grip toggles it)
  marks: 0,  // "mark" notes sent from the headset (a held right grip)
  // Per grip: whether the last headset frame saw it squeezed, and how long (ms) the last
  // squeeze that ended lasted by the frames that saw it: for tests.
  grips: { left: { down: false, heldMs: null as number | null }, right: { down: false, heldMs: null as number | null } },
  // Set to [] (tests) to log each rendered frame: when (ms) and where the first arm's tip was
  // drawn (ROS world frame), the last 2,000.
  trace: null as { at: number; tip: number[] }[] | null,
  drawDelayMs: 0,  // how far behind the newest state the robot is drawn (interpolate.ts)
  noticeAccepted: false,  // the recording notice was read (or nothing is recorded): inputs may go
};
(window as unknown as { deimos: typeof status }).deimos = status;  // for tests and the console
// Where each ghost (a task place) is drawn now, in the world's ROS frame, and whether it shows: for tests.
(window as unknown as { deimosGhosts: () => { p: number[]; visible: boolean }[] }).deimosGhosts = () => ghosts.map((g) => {
  g.updateWorldMatrix(true, false);
  return { p: threeToRos(new THREE.Vector3().setFromMatrixPosition(g.matrixWorld)), visible: g.visible };
});

// --- Rendering. -------------------------------------------------------------------------------
const canvas = document.getElementById('view') as HTMLCanvasElement;
const { renderer, scene } = makeStage(canvas);
renderer.setSize(window.innerWidth, window.innerHeight);
renderer.xr.enabled = true;
renderer.xr.setReferenceSpaceType('local-floor');
const camera = new THREE.PerspectiveCamera(75, window.innerWidth / window.innerHeight, 0.03, 60);
// The XR rig: local-floor (y up, -z forward) placed at the person's stage in the world.
const xrRig = new THREE.Group();
xrRig.matrixAutoUpdate = false;
const xrRigMatrix = new THREE.Matrix4();  // the stage in the world, local-floor's -z along the stage's x
let bodyNow = { scale: 1, centre: [0, 0] };  // the state's body: the stage scaled to the robot's size
const deskStage = new THREE.Matrix4();
xrRig.add(camera);
scene.add(xrRig);
const orbit = new OrbitControls(camera, canvas);
orbit.enabled = role === 'spectator';
window.addEventListener('resize', () => {
  camera.aspect = window.innerWidth / window.innerHeight;
  camera.updateProjectionMatrix();
  renderer.setSize(window.innerWidth, window.innerHeight);
});

// The robot, the world, the objects; a detached gripper is drawn at the hand's target.
let models: Models | null = null;
let robot: Rig | null = null;
let ghosts: THREE.Object3D[] = [];  // the task's places: where each object is to go

// For tests: how many pixels of the view the robot (and its shadow) covers, by drawing the view
// once without it and comparing.
(window as unknown as { deimosRobotPixels: () => number }).deimosRobotPixels = () => {
  if (!robot || status.inXR) return 0;
  const gl = renderer.getContext();
  const read = () => {
    renderer.render(scene, camera);
    const px = new Uint8Array(gl.drawingBufferWidth * gl.drawingBufferHeight * 4);
    gl.readPixels(0, 0, gl.drawingBufferWidth, gl.drawingBufferHeight, gl.RGBA, gl.UNSIGNED_BYTE, px);
    return px;
  };
  const shown = read();
  robot.root.visible = false;
  const hidden = read();
  robot.root.visible = true;
  renderer.render(scene, camera);
  let n = 0;
  for (let i = 0; i < shown.length; i += 4) {
    if (Math.abs(shown[i] - hidden[i]) + Math.abs(shown[i + 1] - hidden[i + 1]) + Math.abs(shown[i + 2] - hidden[i + 2]) > 30) n += 1;
  }
  return n;
};

async function load(welcome: Welcome) {
  const url = (path: string) => withRoom(path);
  models = await Models.load(scene, welcome, welcome.robot.arms.length, url);
  robot = models.robot;
  // The operator looks out of the head, not at its inside (on a fixed base, from their own eyes).
  if (welcome.robot.base !== 'fixed') robot.hidePartOf(welcome.robot.eye_link);
  ghosts = await Models.ghostsOf(scene, welcome, url, models.world);
  // A mirror, so the person can see their robot body.
  const mirror = new Reflector(new THREE.PlaneGeometry(1.0, 2.0), {
    textureWidth: 512, textureHeight: 1024, color: 0xb8bcc0,
  });
  mirror.position.copy(rosToThree(1.0, 1.6, 1.05));
  mirror.rotation.y = Math.PI;  // facing -y in ROS (towards the robot's start)
  scene.add(mirror);
  // The stage in the world; local-floor's -z (forward) along the stage's x.
  stageInWorld(welcome.stage, undefined, xrRigMatrix);
  xrRig.matrix.copy(xrRigMatrix);
  xrRig.matrixWorldNeedsUpdate = true;
  status.ready = true;
}

// The states as they come; each frame draws the moment between the last two (interpolate.ts).
const interpolator = new Interpolator();
function applyState(m: Moment) {
  if (!models || !robot) return;
  robot.hide = role === 'operator' && (status.inXR || status.view === 'first');
  models.show(m);
  const placed = status.state?.task?.placed;
  ghosts.forEach((g, i) => { g.visible = !placed?.[i]; });
}

// The person's own controllers, drawn where the headset says they are this frame (not where
// the last state put the robot's hands): a grip-sized handle and a short pointer.
const controllerModels = ['left', 'right'].map(() => {
  const g = new THREE.Group();
  const material = new THREE.MeshStandardMaterial({ color: 0x2b2f36, roughness: 0.6 });
  const handle = new THREE.Mesh(new THREE.CylinderGeometry(0.016, 0.02, 0.1, 16), material);
  handle.rotation.x = Math.PI / 2;  // along the grip's -z (forward) and +z
  g.add(handle);
  const pointer = new THREE.Mesh(new THREE.CylinderGeometry(0.002, 0.002, 0.15, 6),
    new THREE.MeshBasicMaterial({ color: 0x7fd0ff }));
  pointer.rotation.x = Math.PI / 2;
  pointer.position.z = -0.125;
  g.add(pointer);
  g.matrixAutoUpdate = false;
  g.visible = false;
  xrRig.add(g);
  return g;
});

// --- The connection (in a worker: connection.ts). ----------------------------------------------------
const connection = new Connection(`${location.protocol === 'https:' ? 'wss' : 'ws'}://${location.host}` +
  withRoom('/ws', `role=${role}`), {
  open: () => { status.connected = true; },
  closed: () => { status.connected = false; },
  message: (msg: ServerMessage) => {
    if (msg.type === 'welcome') {
      status.welcome = msg;
      // The pseudonym chosen before (this tab's), for the episodes of this connection.
      const player = sessionStorage.getItem('deimos-player');
      if (role === 'operator' && player) connection.send({ type: 'player', name: player });
      if (!status.ready) void load(msg);
    } else if (msg.type === 'state') {
      status.state = msg;
      interpolator.push(msg, performance.now());
      // A robot much smaller or larger than the person: the view from its eyes (state.body).
      if (status.welcome && (msg.body.scale !== bodyNow.scale || msg.body.centre[0] !== bodyNow.centre[0] || msg.body.centre[1] !== bodyNow.centre[1])) {
        bodyNow = msg.body;
        stageInWorld(status.welcome.stage, bodyNow, xrRigMatrix);
      }
      status.states += 1;
      if (msg.recording_state) status.record = { available: true, on: msg.recording_state !== 'paused' };
      for (const ev of msg.events) onEvent(ev);
    } else if (msg.type === 'pong') {
      status.latencyMs = performance.now() - msg.t;
    } else if (msg.type === 'error') {
      status.errors.push(msg.message);
      if (status.errors.length > 20) status.errors.shift();
    }
  },
});
setInterval(() => connection.send({ type: 'ping', t: performance.now() }), 1000);
// Before the first episode: a notice that the session is recorded. Nothing is sent (so nothing
// recorded) until the person starts, with recording or without; once per browser tab.
const notice = document.getElementById('notice') as HTMLDivElement;
function startSession(record: boolean) {
  notice.hidden = true;
  const player = (document.getElementById('notice-player') as HTMLInputElement).value.trim().slice(0, 32);
  if (player) {
    sessionStorage.setItem('deimos-player', player);
    connection.send({ type: 'player', name: player });  // before any input: the first episode has it
  }
  status.noticeAccepted = true;
  sessionStorage.setItem('deimos-notice', 'seen');
  if (!record && status.record.on) toggleRecording();
}
document.getElementById('notice-start')!.addEventListener('click', () => startSession(true));
document.getElementById('notice-no-record')!.addEventListener('click', () => startSession(false));
fetch(withRoom('/api/recording'))
  .then((r) => r.json()).then((j) => {
    status.record = { available: !!j.available, on: !!j.record };
    if (role === 'operator' && status.record.available && sessionStorage.getItem('deimos-notice') !== 'seen') {
      if (j.db) document.getElementById('notice-db')!.textContent = j.db;
      notice.hidden = false;
    } else {
      status.noticeAccepted = true;
    }
  }).catch(() => { status.noticeAccepted = true; });
function toggleRecording() {
  if (role !== 'operator' || !status.record.available) return;
  status.record.on = !status.record.on;
  connection.send({ type: 'recording', record: status.record.on });
}

function annotate(text: string) {
  connection.send({ type: 'annotate', text: text.slice(0, 500) });
}

function onEvent(ev: Event) {
  const hand = (arm: string) => status.welcome?.robot.arms.find((a) => a.name === arm)?.hand;
  if (ev.event === 'collision_begin') status.collisions.add(`${ev.robot_link}/${ev.furniture_link}`);
  if (ev.event === 'collision_end') status.collisions.delete(`${ev.robot_link}/${ev.furniture_link}`);
  if (ev.event === 'detached' && typeof ev.arm === 'string') vibrate(hand(ev.arm), 0.8, 120);
  if (ev.event === 'collision_begin') vibrate('left', 0.4, 60), vibrate('right', 0.4, 60);
}

function vibrate(hand: string | undefined, intensity: number, ms: number) {
  const session = renderer.xr.getSession();
  if (!session || !hand) return;
  for (const source of session.inputSources) {
    if (source.handedness !== hand) continue;
    const actuator = (source.gamepad as unknown as { hapticActuators?: { pulse(v: number, d: number): void }[] })?.hapticActuators?.[0];
    actuator?.pulse(intensity, ms);
  }
}

// --- The person at a desk: keyboard and mouse. ------------------------------------------------------
const desk = newDesk();
(window as unknown as { deimosDesk: typeof desk }).deimosDesk = desk;  // the person at the desk, for tests
const keys = new Set<string>();
window.addEventListener('keydown', (e) => {
  if (e.shiftKey && deskNudge(desk, e.code)) return;  // a fine step, not a held key
  if (!e.repeat) keys.add(e.code);
  if (e.code === 'KeyG' && !e.repeat) deskPointDown(desk);
  if (e.code === 'Digit1' || e.code === 'Digit2') {
    desk.selected = e.code === 'Digit1' ? 0 : 1;
    // A robot with one arm: the hand picked takes it (if the other has it).
    const arms = status.state?.arms ?? [];
    desk.take = arms.length === 1 && arms[0].hand !== (desk.selected === 0 ? 'left' : 'right');
  }
  if (e.code === 'KeyR') desk.reset = true;
  if (e.code === 'KeyP') toggleRecording();
  if (e.code === 'KeyN' && !status.inXR) {  // a note for the episode (an experimenter's remark, a task step)
    keys.clear();
    const text = window.prompt('A note for the episode being recorded:');
    if (text) annotate(text);
  }
  if (e.code === 'KeyC') desk.calibrate = true;
  if (e.code === 'KeyT') status.view = status.view === 'first' ? 'third' : 'first';
});
window.addEventListener('keyup', (e) => keys.delete(e.code));
canvas.addEventListener('click', () => { if (role === 'operator' && !status.inXR) canvas.requestPointerLock?.(); });
let handDrag = false;  // right button held: the mouse moves the selected hand instead of the view
window.addEventListener('mousemove', (e) => {
  if (document.pointerLockElement !== canvas) return;
  if (handDrag) {
    const h = desk.hands[desk.selected];
    h.y = Math.max(-0.8, Math.min(0.8, h.y - e.movementX * 0.002));
    h.z = Math.max(0.3, Math.min(1.9, h.z - e.movementY * 0.002));
    return;
  }
  desk.yaw -= e.movementX * 0.003;
  desk.pitch = Math.max(-1.2, Math.min(1.2, desk.pitch + e.movementY * 0.003));
});
window.addEventListener('mousedown', (e) => {
  if (document.pointerLockElement !== canvas) return;
  if (e.button === 0) desk.hands[desk.selected].trigger = 1;
  if (e.button === 2) handDrag = true;
});
window.addEventListener('mouseup', (e) => {
  if (e.button === 0) desk.hands[desk.selected].trigger = 0;
  if (e.button === 2) handDrag = false;
});
window.addEventListener('contextmenu', (e) => e.preventDefault());
window.addEventListener('wheel', (e) => { desk.hands[desk.selected].x = Math.max(0.1, Math.min(1.2, desk.hands[desk.selected].x - e.deltaY * 0.0005)); });

// --- The person in a headset. ---------------------------------------------------------------
const stickPresses = { left: new Edge(), right: new Edge() };
// A grip button held for a second: the left one switches recording on or off, the right one
// marks the moment in the episode (an annotation "mark"), each confirmed by a pulse. The grips
// move nothing, so a squeeze while grasping (as people do in VR) does no harm unless held.
const gripHolds = { left: new GripHold(1000), right: new GripHold(1000) };
function gripHold(hand: 'left' | 'right', value: number, now: number) {
  const fired = gripHolds[hand].update(value, now);
  status.grips[hand] = { down: gripHolds[hand].down, heldMs: gripHolds[hand].heldMs };
  if (!fired) return;
  if (hand === 'left') {
    toggleRecording();
  } else if (role === 'operator') {
    if (!status.state?.recording) {  // nothing to mark: a faint tick instead of the pulse
      vibrate(hand, 0.2, 40);
      return;
    }
    annotate('mark');
    status.marks += 1;
  }
  vibrate(hand, 0.6, 150);
}
function xrInput(frame: XRFrame): InputMessage | null {
  const space = renderer.xr.getReferenceSpace();
  const session = renderer.xr.getSession();
  if (!space || !session) return null;
  const viewer = frame.getViewerPose(space);
  if (!viewer) return null;
  const hands: [Hand | null, Hand | null] = [null, null];
  const seen = [false, false];
  for (const source of session.inputSources) {
    if (!source.gripSpace || (source.handedness !== 'left' && source.handedness !== 'right')) continue;
    const pose = frame.getPose(source.gripSpace, space);
    if (!pose) continue;
    const { position: gp, orientation: go } = pose.transform;
    status.xrGrip[source.handedness] = { p: [gp.x, gp.y, gp.z], q: [go.x, go.y, go.z, go.w] };
    const model = controllerModels[source.handedness === 'left' ? 0 : 1];
    model.matrix.fromArray(pose.transform.matrix);
    model.matrixWorldNeedsUpdate = true;
    seen[source.handedness === 'left' ? 0 : 1] = true;
    const b = source.gamepad?.buttons ?? [];
    const axes = source.gamepad?.axes ?? [];
    gripHold(source.handedness, b[1]?.value ?? 0, performance.now());
    hands[source.handedness === 'left' ? 0 : 1] = handFromController(pose.transform.position, pose.transform.orientation, b, axes);
  }
  controllerModels.forEach((m, i) => { m.visible = seen[i]; });
  // Right thumbstick press: arms back to rest; left: recalibrate (stand upright, arms forward).
  const reset = stickPresses.right.rose(hands[1]?.stick_press ?? false);
  const calibrate = stickPresses.left.rose(hands[0]?.stick_press ?? false);
  const t = viewer.transform;
  return { type: 'input', t: performance.now() / 1000, head: xrToStage(t.position, t.orientation), hands,
           reset_arms: reset, calibrate };
}

// --- The enter-VR button (the page's own). ---------------------------------------------------------
const vrButton = document.getElementById('enter-vr') as HTMLButtonElement;
void navigator.xr?.isSessionSupported('immersive-vr').then((ok) => { vrButton.hidden = !ok || role !== 'operator'; });
vrButton.addEventListener('click', async () => {
  const session = await navigator.xr!.requestSession('immersive-vr', { requiredFeatures: ['local-floor'] });
  await renderer.xr.setSession(session);
  status.inXR = true;
  session.addEventListener('end', () => { status.inXR = false; });
});

// --- The heads-up display. ---------------------------------------------------------------------------
const hud = document.getElementById('hud') as HTMLDivElement;
const hudText = () => formatHud(status, role);

// In the headset the page is not visible: the same text on a panel below the line of sight.
const hudCanvas = document.createElement('canvas');
hudCanvas.width = 1024;
hudCanvas.height = 256;
const hudTexture = new THREE.CanvasTexture(hudCanvas);
const hudPanel = new THREE.Mesh(new THREE.PlaneGeometry(0.5, 0.125),
  new THREE.MeshBasicMaterial({ map: hudTexture, transparent: true, depthTest: false }));
hudPanel.position.set(0, -0.22, -0.7);
hudPanel.rotation.x = -0.3;
hudPanel.renderOrder = 10;
hudPanel.visible = false;
camera.add(hudPanel);
function drawVrHud(text: string) {
  const g = hudCanvas.getContext('2d')!;
  g.clearRect(0, 0, hudCanvas.width, hudCanvas.height);
  g.fillStyle = 'rgba(20, 24, 30, 0.75)';
  g.fillRect(0, 0, hudCanvas.width, hudCanvas.height);
  g.fillStyle = '#f4f6f8';
  g.font = '30px system-ui, sans-serif';
  text.split('\n').slice(0, 6).forEach((line, i) => g.fillText(line, 20, 44 + i * 40));
  hudTexture.needsUpdate = true;
}

// --- The loop. ------------------------------------------------------------------------------------
let last = performance.now(), frames = 0, fpsSince = last;
renderer.setAnimationLoop((time, frame) => {
  const now = performance.now();
  const dt = Math.min(0.1, (now - last) / 1000);
  last = now;
  if (role === 'operator' && status.noticeAccepted) {
    const message = frame ? xrInput(frame) : deskStep(desk, keys, dt, performance.now() / 1000);
    if (message) connection.input(message);
  }
  const moment = interpolator.at(now);
  if (moment) applyState(moment);
  status.drawDelayMs = interpolator.delay;
  if (status.inXR) {
    xrRig.matrix.copy(xrRigMatrix);  // the headset's local-floor is the person's stage
    xrRig.matrixWorldNeedsUpdate = true;
  } else if (robot && status.welcome) {
    placeDeskCamera();
  }
  renderer.render(scene, camera);
  if (status.inXR) status.xrEye = threeToRos(new THREE.Vector3().setFromMatrixPosition(renderer.xr.getCamera().matrixWorld));
  if (status.trace && robot && status.welcome?.robot.arms.length) {
    const tip = robot.linkMatrix(status.welcome.robot.arms[0].tip);
    if (tip) {
      status.trace.push({ at: now, tip: threeToRos(new THREE.Vector3().setFromMatrixPosition(tip)) });
      if (status.trace.length > 2000) status.trace.shift();
    }
  }
  frames += 1;
  if (now - fpsSince > 500) {
    status.fps = (frames * 1000) / (now - fpsSince);
    frames = 0;
    fpsSince = now;
    const text = hudText();
    hud.textContent = text;
    hudPanel.visible = status.inXR;
    if (status.inXR) drawVrHud(text);
  }
  void time;
});

const eyePosition = new THREE.Vector3();
function placeDeskCamera() {
  if (role === 'spectator') {
    orbit.update();
    return;
  }
  const eye = robot!.linkMatrix(status.welcome!.robot.eye_link);
  if (!eye) return;
  // xrRig carries the stage placement for XR; at the desk the camera is set in world terms.
  xrRig.matrix.identity();
  xrRig.matrixWorldNeedsUpdate = true;
  const s = status.welcome!.stage;
  if (status.welcome!.robot.base === 'fixed') {
    // The robot stays put: the person looks from their own eyes (local-floor), wherever they walked.
    eyePosition.set(-desk.y, desk.eye, -desk.x).applyMatrix4(stageInWorld(s, bodyNow, deskStage));
  } else {
    eyePosition.setFromMatrixPosition(eye);
  }
  const yaw = desk.yaw + s.yaw, pitch = desk.pitch;
  const dir = rosToThree(Math.cos(pitch) * Math.cos(yaw), Math.cos(pitch) * Math.sin(yaw), -Math.sin(pitch));
  if (status.view === 'first') {
    camera.position.copy(eyePosition);
    camera.lookAt(eyePosition.clone().add(dir));
  } else {
    camera.position.copy(eyePosition).addScaledVector(dir, -2.2).add(new THREE.Vector3(0, 0.6, 0));
    camera.lookAt(eyePosition);
  }
}

if (role === 'spectator') {
  camera.position.copy(rosToThree(-1.6, -2.4, 2.4));
  orbit.target.copy(rosToThree(0.6, 0, 0.8));
  orbit.update();
}
