// Generated from protocol/protocol.schema.json by web/tools/schema-to-ts.mjs: do not edit.
// The wire protocol (docs/protocol.md); the server is tested against the same schema.

export type Vec3 = [number, number, number];

export type StagePoint = number[];

/** [x, y, z, w], a unit quaternion */
export type Quaternion = number[];

/** [x, y, z, qx, qy, qz, qw] in the world: metres, a unit quaternion */
export type PoseArray = number[];

export type StagePose = {
  p: StagePoint;
  q: Quaternion;
  [key: string]: unknown;
};

export type Hand = {
  p: StagePoint;
  q: Quaternion;
  trigger?: number;
  grip?: number;
  stick?: number[];
  a?: boolean;
  b?: boolean;
  stick_press?: boolean;
  [key: string]: unknown;
};

export type InputMessage = {
  type: "input";
  seq?: number;
  t?: number;
  head?: StagePose | null;
  hands?: [Hand | null, Hand | null];
  reset_arms?: boolean;
  calibrate?: boolean;
  [key: string]: unknown;
};

export type ResetWorldMessage = {
  type: "reset_world";
  [key: string]: unknown;
};

export type PingMessage = {
  type: "ping";
  t?: number;
  [key: string]: unknown;
};

export type RecordingMessage = {
  type: "recording";
  record: boolean;
  task?: string;
  [key: string]: unknown;
};

export type AnnotateMessage = {
  type: "annotate";
  text: string;
  [key: string]: unknown;
};

export type PlayerMessage = {
  type: "player";
  name: string;
  [key: string]: unknown;
};

export type ClientMessage = InputMessage | ResetWorldMessage | PingMessage | RecordingMessage | AnnotateMessage | PlayerMessage;

export type Dof = {
  name: string;
  lower?: number;
  upper?: number;
};

export type Arm = {
  name: string;
  hand: "left" | "right";
  tip: string;
};

export type Asset = {
  name: string;
  glb: string;
};

export type Welcome = {
  type: "welcome";
  protocol: 1;
  role: "operator" | "spectator";
  rate: number;
  robot: {
    name: string;
    glb: string;
    dofs: Dof[];
    arms: Arm[];
    eye_link: string;
    base: "mobile" | "fixed";
  };
  world: {
    name: string;
    glb: string;
    objects: Asset[];
    dofs: string[];
    task: TaskCard | null;
  };
  stage: {
    p: Vec3;
    yaw: number;
  };
};

/** the task card the operator is asked to do: its label, what they read, each object's place in the world (the client draws a ghost there; a place on a moving furniture link also gives the link and its pose in the link's frame, and its ghost moves with the link) */
export type TaskCard = {
  name: string;
  title: string;
  text: string;
  goals: {
    joint: string;
    at_least: unknown;
    at_most: unknown;
  }[];
  places: {
    object: string;
    pose: PoseArray;
    upright: boolean;
    link?: string;
    link_pose?: PoseArray;
  }[];
};

/** the operator's attempt, judged by the simulation: s since it began (frozen when done), each place of welcome.world.task placed or not, then each of its goals reached or not */
export type TaskState = {
  elapsed: number;
  done: boolean;
  placed: boolean[];
};

export type ArmState = {
  attached: boolean;
  hand: "left" | "right";
  reason: string | null;
  resting: boolean;
  error: number;
  target: PoseArray;
  gripper: number;
  holding: string | null;
};

/** fields as in deimos sim --json */
export type Event = {
  time: number;
  event: string;
  [key: string]: unknown;
};

export type State = {
  type: "state";
  tick: number;
  t: number;
  input_seq: number;
  operator: boolean;
  recording: number | null;
  recording_state: "paused" | "ready" | "starting" | "recording" | "buffering" | "spilled" | null;
  task: TaskState | null;
  base: PoseArray;
  body: {
    scale: number;
    centre: number[];
  };
  q: number[];
  furniture_q: number[];
  objects: PoseArray[];
  arms: ArmState[];
  events: Event[];
};

export type ErrorMessage = {
  type: "error";
  message: string;
};

export type Pong = {
  type: "pong";
  t: number;
};

export type ServerMessage = Welcome | State | ErrorMessage | Pong;

export type EpisodeInfo = {
  id: number;
  task: string;
  robot: string;
  world: string;
  rate: number;
  started: number;
  ended: number;
  complete: boolean;
  frames: number;
  events: number;
  dofs: string[];
  objects: string[];
  arms: string[];
  furniture_dofs: string[];
  [key: string]: unknown;
};

export type EpisodeEvent = {
  t: number;
  kind: string;
  subject: string;
  other: string;
  value: number;
};

/** one pick-and-place as the server segments it; times in s on the episode's clock, -1: no such moment */
export type PickAndPlace = {
  object: string;
  gripper: string;
  from: string;
  to: string;
  grasp_start: number;
  grasp: number;
  lift_off: number;
  place_start: number;
  set_down: number;
  release: number;
  release_end: number;
  [key: string]: unknown;
};

/** GET /api/episodes/N: EpisodeInfo with its events and pick-and-places */
export type Episode = {
  id: number;
  task: string;
  robot: string;
  world: string;
  rate: number;
  started: number;
  ended: number;
  complete: boolean;
  frames: number;
  events: number;
  dofs: string[];
  objects: string[];
  arms: string[];
  furniture_dofs: string[];
  event_list: EpisodeEvent[];
  pick_and_places: PickAndPlace[];
  [key: string]: unknown;
};

export type ArmFrame = {
  attached: boolean;
  error: number;
  target: PoseArray;
  gripper: number;
  holding: number;
};

/** GET /api/episodes/N/frames: columns, one entry per frame */
export type Frames = {
  episode: number;
  from: number;
  limit: number;
  tick: number[];
  t: number[];
  base: PoseArray[];
  q: number[][];
  objects: PoseArray[][];
  furniture_q: number[][];
  arms: ArmFrame[][];
  link_names?: string[];
  links?: PoseArray[][];
};
