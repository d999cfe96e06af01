// A robot (or world) glb made by `deimos export`, driven from joint positions through the joint
// metadata every link node carries in `extras` (docs/formats.md). No second URDF loader.
import * as THREE from 'three';
import { GLTFLoader } from 'three/examples/jsm/loaders/GLTFLoader.js';
import { rosPoseToThree, type PoseArray } from './frames';

interface JointExtras {
  name: string;
  type: string;
  axis: [number, number, number];
  origin_xyz: [number, number, number];
  origin_quat_xyzw: [number, number, number, number];
  mimic?: { joint: string; multiplier: number; offset: number };
}

export class Rig {
  /** Place this in the scene; it carries the model's base pose. */
  readonly root = new THREE.Group();
  readonly links = new Map<string, THREE.Object3D>();
  private joints: { node: THREE.Object3D; joint: JointExtras; origin: THREE.Matrix4; axis: THREE.Vector3; dof: number; leader: number }[] = [];
  private hidden: THREE.Object3D | null = null;
  hide = false;

  private constructor(readonly scene: THREE.Object3D) {
    this.root.add(scene);
    this.root.matrixAutoUpdate = false;
    scene.traverse((o) => {
      const link = o.userData?.link as string | undefined;
      if (link) this.links.set(link, o);
      const joint = o.userData?.joint as JointExtras | undefined;
      if (!joint) return;
      const origin = new THREE.Matrix4().compose(
        new THREE.Vector3(...joint.origin_xyz),
        new THREE.Quaternion(...joint.origin_quat_xyzw),
        new THREE.Vector3(1, 1, 1),
      );
      this.joints.push({ node: o, joint, origin, axis: new THREE.Vector3(...joint.axis), dof: -1, leader: -1 });
    });
    scene.traverse((o) => {
      if ((o as THREE.Mesh).isMesh) o.frustumCulled = false;  // skinned: bounds move with the bones
    });
  }

  static async load(url: string): Promise<Rig> {
    const gltf = await new GLTFLoader().loadAsync(url);
    return new Rig(gltf.scene);
  }

  /** Tells the rig the server's DOF order (welcome.robot.dofs). */
  bind(dofNames: string[]) {
    const index = new Map(dofNames.map((n, i) => [n, i]));
    for (const j of this.joints) {
      j.dof = index.get(j.joint.name) ?? -1;
      j.leader = j.joint.mimic ? index.get(j.joint.mimic.joint) ?? -1 : -1;
    }
  }

  /** Moves every joint node: local = origin * motion(position). */
  setConfiguration(q: number[]) {
    const motion = new THREE.Matrix4();
    const local = new THREE.Matrix4();
    for (const j of this.joints) {
      let v = 0;
      if (j.joint.mimic) {
        v = j.leader >= 0 ? j.joint.mimic.multiplier * q[j.leader] + j.joint.mimic.offset : 0;
      } else if (j.dof >= 0) {
        v = q[j.dof];
      } else {
        continue;  // fixed
      }
      if (j.joint.type === 'revolute' || j.joint.type === 'continuous') motion.makeRotationAxis(j.axis, v);
      else if (j.joint.type === 'prismatic') motion.makeTranslation(j.axis.x * v, j.axis.y * v, j.axis.z * v);
      else continue;
      local.copy(j.origin).multiply(motion);
      local.decompose(j.node.position, j.node.quaternion, j.node.scale);
    }
    // The hidden part collapses (its bones scaled to nothing, so the skin follows).
    if (this.hidden) this.hidden.scale.setScalar(this.hide ? 1e-6 : 1);
  }

  /** Marks the part that moves with `link` (from its nearest moving joint down) for hiding:
   *  the robot's own head, seen from inside it. Toggle with `hide`. */
  hidePartOf(link: string) {
    let o: THREE.Object3D | null = this.links.get(link) ?? null;
    while (o) {
      const j = o.userData?.joint as JointExtras | undefined;
      if (j && j.type !== 'fixed') break;
      o = o.parent;
    }
    this.hidden = o;
  }

  /** Places the model's base at a ROS-frame pose. */
  setBase(pose: PoseArray) {
    rosPoseToThree(pose, this.root.matrix);
    this.root.matrixWorldNeedsUpdate = true;
  }

  /** World matrix of a link (three.js frame). */
  linkMatrix(link: string): THREE.Matrix4 | undefined {
    const o = this.links.get(link);
    if (!o) return undefined;
    o.updateWorldMatrix(true, false);
    return o.matrixWorld;
  }
}
