// Frame conversions between WebXR (y up, -z forward) and the robot's stage (ROS: z up, x forward).
import assert from 'node:assert/strict';
import { test } from 'node:test';
import * as THREE from 'three';
import { rosPoseToThree, rosPoseUnderLink, rosToThree, stageInWorld, stagePose, threeToRos, xrToStage } from '../../src/frames';

const near = (a: number[], b: number[], eps = 1e-9) =>
  assert.ok(a.every((v, i) => Math.abs(v - b[i]) < eps), `${JSON.stringify(a)} != ${JSON.stringify(b)}`);

test('a point in local-floor is the same point in the stage: x = -z, y = -x, z = y', () => {
  const { p } = xrToStage(new THREE.Vector3(0.2, 1.6, -0.5), new THREE.Quaternion());
  near(p, [0.5, -0.2, 1.6]);
});

test('a controller pointing along -z (WebXR forward) points along the stage x', () => {
  const { q } = xrToStage(new THREE.Vector3(), new THREE.Quaternion());
  near(q, [0, 0, 0, 1]);
  // Turned 90 degrees left about WebXR's y: it points along -x in WebXR, +y (left) in the stage.
  const left = xrToStage(new THREE.Vector3(), new THREE.Quaternion().setFromAxisAngle(new THREE.Vector3(0, 1, 0), Math.PI / 2));
  const R = new THREE.Matrix4().makeRotationFromQuaternion(new THREE.Quaternion(...(left.q as [number, number, number, number])));
  const x = new THREE.Vector3(1, 0, 0).applyMatrix4(R);
  near([x.x, x.y, x.z], [0, 1, 0]);
});

test('the renderer world: ROS z up becomes three.js y up, ROS y (left) becomes -z, and back', () => {
  const v = rosToThree(1, 2, 3);
  near([v.x, v.y, v.z], [1, 3, -2]);
  near(threeToRos(v), [1, 2, 3]);
});

test('stagePose: yaw turns about z, pitch looks down', () => {
  const { p, q } = stagePose(1, 2, 1.6, Math.PI / 2, 0.3);
  near(p, [1, 2, 1.6]);
  const R = new THREE.Matrix4().makeRotationFromQuaternion(new THREE.Quaternion(...(q as [number, number, number, number])));
  const forward = new THREE.Vector3(1, 0, 0).applyMatrix4(R);
  near([forward.x, forward.y], [0, Math.cos(0.3)], 1e-9);
  assert.ok(forward.z < 0, 'a positive pitch looks down');
});

test('a model under a link node (ROS axes, under the glb root rotation) is where its pose in the link frame puts it', () => {
  // The link at X_WL (ROS): a drawer pulled 0.3 m along -x, turned 30 degrees; its node's world
  // matrix is the glb root's rotation times X_WL.
  const q_WL = new THREE.Quaternion().setFromAxisAngle(new THREE.Vector3(0, 0, 1), Math.PI / 6);
  const X_WL = new THREE.Matrix4().compose(new THREE.Vector3(1.15, -0.05, 0.63), q_WL, new THREE.Vector3(1, 1, 1));
  const node = new THREE.Matrix4().makeRotationX(-Math.PI / 2).multiply(X_WL);
  const X_LO = [-0.15, 0.02, -0.055, 0, 0, Math.sin(0.2), Math.cos(0.2)];
  const under = new THREE.Matrix4().copy(node).multiply(rosPoseUnderLink(X_LO));
  // The same as placing the model at X_WL * X_LO in the world.
  const m = new THREE.Matrix4().compose(new THREE.Vector3(X_LO[0], X_LO[1], X_LO[2]),
    new THREE.Quaternion(X_LO[3], X_LO[4], X_LO[5], X_LO[6]), new THREE.Vector3(1, 1, 1));
  const X_WO = new THREE.Matrix4().copy(X_WL).multiply(m);
  const p = new THREE.Vector3(), q = new THREE.Quaternion();
  X_WO.decompose(p, q, new THREE.Vector3());
  const world = rosPoseToThree([p.x, p.y, p.z, q.x, q.y, q.z, q.w]);
  near(under.elements, world.elements);
});

test('the XR rig puts a stage point where the server maps it, scaled about the body centre', () => {
  // The stage at (1, 2) in the world turned 90 degrees left; the person calibrated standing at
  // stage (0.5, -0.2), for a robot half their eye height. A headset at stage (0.5, -0.2, 1.6)
  // (local-floor (0.2, 1.6, -0.5)) is seen from 0.8 m; a hand 0.4 m in front of the centre is
  // 0.2 m in front, as BodyMapping maps them (centre + scale (p - centre)).
  const stage = { p: [1, 2, 0], yaw: Math.PI / 2 }, body = { scale: 0.5, centre: [0.5, -0.2] };
  const rig = stageInWorld(stage, body);
  const world = (xr: THREE.Vector3) => threeToRos(xr.clone().applyMatrix4(rig));
  const expect = (s: number[]) => {  // the server's mapping, stage -> world
    const m = [body.centre[0] + body.scale * (s[0] - body.centre[0]), body.centre[1] + body.scale * (s[1] - body.centre[1]), body.scale * s[2]];
    return [1 - m[1], 2 + m[0], m[2]];  // turned 90 degrees left, then placed
  };
  near(world(new THREE.Vector3(0.2, 1.6, -0.5)), expect([0.5, -0.2, 1.6]), 1e-9);
  near(world(new THREE.Vector3(0.2, 1.2, -0.9)), expect([0.9, -0.2, 1.2]), 1e-9);
  // Unscaled it is the stage placement alone.
  near(threeToRos(new THREE.Vector3(0.2, 1.6, -0.5).applyMatrix4(stageInWorld(stage))), [1 + 0.2, 2 + 0.5, 1.6], 1e-9);
});
