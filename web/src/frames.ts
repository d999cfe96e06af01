// Frame conversions at the client's edges (docs/protocol.md). The server speaks ROS frames: z up,
// x forward, y left. three.js and glTF are y up; WebXR's local-floor is x right, y up, z back.
import * as THREE from 'three';

/** [x, y, z, qx, qy, qz, qw] as the server sends a pose. */
export type PoseArray = number[];

// ROS -> three.js (the glTF exporter's root rotation): (x, y, z) -> (x, z, -y).
const R_THREE_ROS = new THREE.Matrix4().makeRotationX(-Math.PI / 2);
const R_ROS_THREE = R_THREE_ROS.clone().invert();

/** A ROS-frame pose as a three.js matrix (world y-up). */
export function rosPoseToThree(p: PoseArray, out = new THREE.Matrix4()): THREE.Matrix4 {
  const m = new THREE.Matrix4().compose(
    new THREE.Vector3(p[0], p[1], p[2]),
    new THREE.Quaternion(p[3], p[4], p[5], p[6]),
    new THREE.Vector3(1, 1, 1),
  );
  return out.copy(R_THREE_ROS).multiply(m).multiply(R_ROS_THREE);
}

/** A ROS-frame pose in a link's frame as the matrix of a glb model (y up) placed under that
 *  link's node: `deimos export`'s link nodes are in ROS axes, under the root's rotation. */
export function rosPoseUnderLink(p: PoseArray, out = new THREE.Matrix4()): THREE.Matrix4 {
  out.compose(new THREE.Vector3(p[0], p[1], p[2]), new THREE.Quaternion(p[3], p[4], p[5], p[6]), new THREE.Vector3(1, 1, 1));
  return out.multiply(R_ROS_THREE);
}

/** A point in ROS coordinates to three.js coordinates. */
export function rosToThree(x: number, y: number, z: number): THREE.Vector3 {
  return new THREE.Vector3(x, z, -y);
}

/** A point in three.js coordinates to ROS coordinates. */
export function threeToRos(v: THREE.Vector3): [number, number, number] {
  return [v.x, -v.z, v.y];
}

// WebXR local-floor -> the person's stage in ROS axes: stage x = -xr z, y = -xr x, z = xr y.
const C = new THREE.Matrix4().set(0, 0, -1, 0, -1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 1);
const C_T = C.clone().transpose();

/** An XR pose (local-floor) as the stage pose the server wants: {p, q} with q as [x, y, z, w]. */
export function xrToStage(position: DOMPointReadOnly | THREE.Vector3, orientation: DOMPointReadOnly | THREE.Quaternion) {
  const m = new THREE.Matrix4().compose(
    new THREE.Vector3(position.x, position.y, position.z),
    new THREE.Quaternion(orientation.x, orientation.y, orientation.z, orientation.w),
    new THREE.Vector3(1, 1, 1),
  );
  const s = new THREE.Matrix4().copy(C).multiply(m).multiply(C_T);
  const p = new THREE.Vector3();
  const q = new THREE.Quaternion();
  s.decompose(p, q, new THREE.Vector3());
  return { p: [p.x, p.y, p.z], q: [q.x, q.y, q.z, q.w] };
}

/** A stage pose from position (m) and yaw/pitch (rad): yaw about z (left positive), pitch about y (down positive). */
export function stagePose(x: number, y: number, z: number, yaw: number, pitch = 0, roll = 0) {
  const q = new THREE.Quaternion().setFromEuler(new THREE.Euler(roll, pitch, yaw, 'ZYX'));
  return { p: [x, y, z], q: [q.x, q.y, q.z, q.w] };
}

/** The XR rig's matrix: local-floor placed at the person's stage (ROS position p, yaw) in the
 *  world, local-floor's -z along the stage's x, and scaled by the body's `scale` about its
 *  `centre` (stage x, y on the floor; the state's `body`), so a person in a robot much smaller
 *  or larger than them sees from the robot's eyes: a stage point s is at centre + scale (s - centre). */
export function stageInWorld(stage: { p: number[]; yaw: number }, body = { scale: 1, centre: [0, 0] },
  out = new THREE.Matrix4()): THREE.Matrix4 {
  const s = stage;
  rosPoseToThree([s.p[0], s.p[1], s.p[2], 0, 0, Math.sin(s.yaw / 2), Math.cos(s.yaw / 2)], out);
  out.multiply(new THREE.Matrix4().makeRotationY(-Math.PI / 2));
  const c = new THREE.Vector3(-body.centre[1], 0, -body.centre[0]);  // the centre in local-floor
  const k = body.scale;
  return out.multiply(new THREE.Matrix4().makeTranslation(c.x, c.y, c.z))
    .multiply(new THREE.Matrix4().makeScale(k, k, k))
    .multiply(new THREE.Matrix4().makeTranslation(-c.x, -c.y, -c.z));
}
