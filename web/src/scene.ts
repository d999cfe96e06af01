// What the live client and the replay page both draw: the robot, the furniture and the objects
// from the server's glb models, and a ghost gripper per arm at the hand's target when it is
// detached; and one moment of them (a state, or a recorded frame).
import * as THREE from 'three';
import { rosPoseToThree, rosPoseUnderLink, type PoseArray } from './frames';
import { GHOST_FROM } from './reach';
import { Rig } from './robot_rig';

export interface ModelUrls {
  robot: { glb: string; dofs: { name: string }[] };
  world: { glb: string; dofs: string[]; objects: { glb: string }[] };
}
export interface Moment {
  base: PoseArray; q: number[]; furniture_q: number[]; objects: PoseArray[]; arms: { attached: boolean; error: number; target: PoseArray }[];
}

/** The renderer on `canvas` and the lit kitchen backdrop both pages draw into. */
export function makeStage(canvas: HTMLCanvasElement): { renderer: THREE.WebGLRenderer; scene: THREE.Scene } {
  const renderer = new THREE.WebGLRenderer({ canvas, antialias: true, preserveDrawingBuffer: true });
  renderer.setPixelRatio(Math.min(window.devicePixelRatio, 2));
  const scene = new THREE.Scene();
  scene.background = new THREE.Color(0xdfe6ee);
  scene.add(new THREE.HemisphereLight(0xffffff, 0x8a8070, 2.2));
  const sun = new THREE.DirectionalLight(0xffffff, 1.6);
  sun.position.set(2, 6, 3);
  scene.add(sun);
  return { renderer, scene };
}

export class Models {
  private constructor(readonly robot: Rig, readonly world: Rig, readonly objects: Rig[], readonly ghosts: THREE.Mesh[]) {}

  /** Loads every model into `scene`; `url` adds what the server needs (its token). */
  static async load(scene: THREE.Scene, welcome: ModelUrls, arms: number, url: (path: string) => string): Promise<Models> {
    const robot = await Rig.load(url(welcome.robot.glb));
    robot.bind(welcome.robot.dofs.map((d) => d.name));
    scene.add(robot.root);
    const world = await Rig.load(url(welcome.world.glb));
    world.bind(welcome.world.dofs);
    scene.add(world.root);
    const objects: Rig[] = [];
    for (const o of welcome.world.objects) {
      const rig = await Rig.load(url(o.glb));
      rig.bind([]);
      scene.add(rig.root);
      objects.push(rig);
    }
    const ghostMaterial = new THREE.MeshStandardMaterial({ color: 0xff5533, transparent: true, opacity: 0.55 });
    const ghosts: THREE.Mesh[] = [];
    for (let a = 0; a < arms; ++a) {
      const ghost = new THREE.Mesh(new THREE.BoxGeometry(0.16, 0.03, 0.08), ghostMaterial);
      ghost.matrixAutoUpdate = false;
      ghost.visible = false;
      scene.add(ghost);
      ghosts.push(ghost);
    }
    return new Models(robot, world, objects, ghosts);
  }

  /** Translucent copies of the objects at their task places (welcome.world.task): what the
   *  person is to do, one per place in its order (main.ts hides a place's once the state says
   *  it is placed). A place on a moving link of the world (the drawer's bottom) is a child of
   *  that link's node, so its ghost slides out with the drawer. Each object's glb is loaded
   *  again: a skinned model does not clone. */
  static async ghostsOf(scene: THREE.Scene, welcome: { world: { objects: { name: string; glb: string }[];
    task: { places: { object: string; pose: PoseArray; link?: string; link_pose?: PoseArray }[] } | null } },
  url: (path: string) => string, world: Rig): Promise<THREE.Object3D[]> {
    const ghosts: THREE.Object3D[] = [];
    for (const place of welcome.world.task?.places ?? []) {
      const asset = welcome.world.objects.find((o) => o.name === place.object);
      if (!asset) continue;
      const rig = await Rig.load(url(asset.glb));
      rig.scene.traverse((o) => {
        const mesh = o as THREE.Mesh;
        if (!mesh.isMesh) return;
        mesh.material = new THREE.MeshStandardMaterial({ color: 0x4fc3a1, transparent: true, opacity: 0.35, depthWrite: false });
      });
      const link = place.link !== undefined ? world.links.get(place.link) : undefined;
      if (link && place.link_pose) {
        rosPoseUnderLink(place.link_pose, rig.root.matrix);
        rig.root.matrixWorldNeedsUpdate = true;
        link.add(rig.root);
      } else {
        rig.setBase(place.pose);
        scene.add(rig.root);
      }
      ghosts.push(rig.root);
    }
    return ghosts;
  }

  /** Puts everything where `m` says. */
  show(m: Moment) {
    this.robot.setBase(m.base);
    this.robot.setConfiguration(m.q);
    this.world.setConfiguration(m.furniture_q);
    m.objects.forEach((p, i) => this.objects[i]?.setBase(p));
    m.arms.forEach((arm, i) => {
      const g = this.ghosts[i];
      if (!g) return;
      g.visible = !arm.attached || arm.error > GHOST_FROM;  // detached, or as near the hand as the arm can get
      if (g.visible) rosPoseToThree(arm.target, g.matrix);
      g.matrixWorldNeedsUpdate = true;
    });
  }
}
