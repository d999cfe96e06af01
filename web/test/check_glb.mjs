// check_glb.mjs FILE.glb [POSE.json]: what real consumers make of a Deimos glb, as JSON.
//  - the Khronos glTF validator's report (counts and the non-info messages);
//  - three.js GLTFLoader: the SkinnedMesh skeletons, the bones, and every bone's world position
//    after driving the bones from the joint metadata in `extras` alone with the configuration
//    in POSE.json ({joint: value}; mimic joints follow their leader), in ROS coordinates.
import { readFileSync } from 'node:fs';
import * as THREE from 'three';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';
import validator from 'gltf-validator';

// Node has no DOM: textures decode to a placeholder (the structure is what is checked here).
globalThis.self ??= globalThis;
THREE.ImageLoader.prototype.load = function (url, onLoad) {
  const image = { width: 1, height: 1 };
  setTimeout(() => onLoad && onLoad(image), 0);
  return image;
};

const [file, poseFile] = process.argv.slice(2);
const bytes = new Uint8Array(readFileSync(file));
const pose = poseFile ? JSON.parse(readFileSync(poseFile, 'utf8')) : null;  // null: keep the exported pose

const report = await validator.validateBytes(bytes, { maxIssues: 200, writeTimestamp: false });
const issues = report.issues;
const out = {
  validator: {
    errors: issues.numErrors,
    warnings: issues.numWarnings,
    infos: issues.numInfos,
    messages: issues.messages.filter((m) => m.severity < 2).slice(0, 20).map((m) => `${m.code} ${m.pointer ?? ''}: ${m.message}`),
  },
};

const gltf = await new Promise((resolve, reject) =>
  new GLTFLoader().parse(bytes.buffer.slice(bytes.byteOffset, bytes.byteOffset + bytes.byteLength), '', resolve, reject));
const skinned = [];
gltf.scene.traverse((o) => { if (o.isSkinnedMesh) skinned.push(o); });
const skeletons = new Set(skinned.map((m) => m.skeleton));
const bones = skinned.length ? skinned[0].skeleton.bones : [];
out.three = { skinned_meshes: skinned.length, skeletons: skeletons.size, bones: bones.map((b) => b.name) };

// Drive every joint node from its extras: local = origin * motion(position).
const value = (joint) => {
  if (joint.mimic) return joint.mimic.multiplier * (pose[joint.mimic.joint] ?? 0) + joint.mimic.offset;
  return pose[joint.name] ?? 0;
};
const nodes = [];
if (pose) gltf.scene.traverse((o) => { if (o.userData && o.userData.joint) nodes.push(o); });
for (const node of nodes) {
  const j = node.userData.joint;
  const origin = new THREE.Matrix4().compose(
    new THREE.Vector3(...j.origin_xyz), new THREE.Quaternion(...j.origin_quat_xyzw), new THREE.Vector3(1, 1, 1));
  const axis = new THREE.Vector3(...j.axis);
  const motion = new THREE.Matrix4();
  if (j.type === 'revolute' || j.type === 'continuous') motion.makeRotationAxis(axis, value(j));
  if (j.type === 'prismatic') motion.makeTranslation(axis.x * value(j), axis.y * value(j), axis.z * value(j));
  origin.multiply(motion).decompose(node.position, node.quaternion, node.scale);
}
gltf.scene.updateMatrixWorld(true);
const positions = {};
const p = new THREE.Vector3();
gltf.scene.traverse((o) => {
  if (!o.isBone && !(o.userData && (o.userData.joint || o.userData.robot))) return;
  o.getWorldPosition(p);
  positions[o.name] = [p.x, -p.z, p.y];  // glTF y-up back to ROS z-up
});
out.three.positions = positions;
out.three.animations = gltf.animations.map((a) => ({ name: a.name, tracks: a.tracks.length, duration: a.duration }));
console.log(JSON.stringify(out));
