// The 3D stage and the figure: renderer, camera and orbit controls, the floor, the beat ring, and
// the one figure definition (a sphere per joint, a cylinder per bone). Poses are (24, 3) world
// positions in metres, +y up.
import * as THREE from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';

import { FLOATS_PER_FRAME, JOINTS } from './dance.js';

const canvas = document.getElementById('scene');
const viewport = document.getElementById('viewport');

const renderer = new THREE.WebGLRenderer({ canvas, antialias: true });
renderer.setPixelRatio(Math.min(window.devicePixelRatio || 1, 2));
renderer.shadowMap.enabled = true;
renderer.shadowMap.type = THREE.PCFShadowMap;

const scene = new THREE.Scene();
scene.background = new THREE.Color(0x151821);
scene.fog = new THREE.Fog(0x151821, 9, 24);

const camera = new THREE.PerspectiveCamera(45, 1, 0.05, 100);
const controls = new OrbitControls(camera, canvas);
controls.target.set(0, 0.95, 0);
camera.position.set(1.9, 1.55, 2.9);
controls.enableDamping = true;
controls.minDistance = 0.8;
controls.maxDistance = 15;
controls.maxPolarAngle = Math.PI * 0.495;  // stay above the floor
controls.listenToKeyEvents(canvas);         // arrows pan; shift/ctrl + arrows orbit
canvas.tabIndex = 0;

scene.add(new THREE.HemisphereLight(0xdfe8ff, 0x30281f, 1.6));
const sun = new THREE.DirectionalLight(0xffffff, 2.2);
sun.position.set(3, 6, 4);
sun.castShadow = true;
sun.shadow.mapSize.set(1024, 1024);
Object.assign(sun.shadow.camera, { left: -3, right: 3, top: 3, bottom: -3, near: 0.5, far: 20 });
scene.add(sun, sun.target);

// The floor with a grid of 1 m squares (0.5 m fine lines), drawn into its texture: line
// primitives that cross the near plane are clipped badly by some software renderers.
const FLOOR_METRES = 60;
function gridTexture() {
  const size = 256;
  const c = document.createElement('canvas');
  c.width = c.height = size;
  const g = c.getContext('2d');
  g.fillStyle = '#20242e';
  g.fillRect(0, 0, size, size);
  g.strokeStyle = '#2f3544';
  g.lineWidth = 2;
  g.beginPath();
  g.moveTo(size / 2, 0);
  g.lineTo(size / 2, size);
  g.moveTo(0, size / 2);
  g.lineTo(size, size / 2);
  g.stroke();
  g.strokeStyle = '#4a5368';
  g.lineWidth = 4;
  g.strokeRect(0, 0, size, size);
  const texture = new THREE.CanvasTexture(c);
  texture.colorSpace = THREE.SRGBColorSpace;
  texture.wrapS = texture.wrapT = THREE.RepeatWrapping;
  texture.repeat.set(FLOOR_METRES, FLOOR_METRES);
  texture.anisotropy = renderer.capabilities.getMaxAnisotropy();
  return texture;
}
const floor = new THREE.Mesh(
  new THREE.PlaneGeometry(FLOOR_METRES, FLOOR_METRES),
  new THREE.MeshStandardMaterial({ map: gridTexture(), roughness: 0.95, metalness: 0 }));
floor.rotation.x = -Math.PI / 2;
floor.receiveShadow = true;
scene.add(floor);

// A ring on the floor under the dancer that lights up on the music's beats.
const beatRing = new THREE.Mesh(
  new THREE.RingGeometry(0.55, 0.62, 64),
  new THREE.MeshBasicMaterial({ color: 0xffd166, transparent: true, opacity: 0, depthWrite: false }));
beatRing.rotation.x = -Math.PI / 2;
beatRing.position.y = 0.004;
scene.add(beatRing);
let beatGlow = 0;

// ---- The figure: left side warm, right side cool ---------------------------------------------

const dancer = new THREE.Group();  // lifted so that the dance's lowest point stands on the floor
scene.add(dancer);
const SIDE_COLOURS = { left: 0xff9f43, right: 0x4cc9f0, mid: 0xe9ecf5 };
function sideOf(name) {
  if (name.startsWith('left')) return 'left';
  if (name.startsWith('right')) return 'right';
  return 'mid';
}
const materials = Object.fromEntries(Object.entries(SIDE_COLOURS).map(
  ([side, colour]) => [side, new THREE.MeshStandardMaterial({ color: colour, roughness: 0.45 })]));
const jointGeometry = new THREE.SphereGeometry(0.034, 16, 12);
const headGeometry = new THREE.SphereGeometry(0.095, 24, 16);
const boneGeometry = new THREE.CylinderGeometry(0.022, 0.022, 1, 12);
boneGeometry.translate(0, 0.5, 0);  // spans y in [0, 1]: scaled to the bone's length
let figure = null;  // {parents, joints: Mesh[], bones: (Mesh|null)[]}
const shownPose = new Float32Array(FLOATS_PER_FRAME);

export function hasFigure() {
  return figure !== null;
}

// The figure of a skeleton: `parents` (24, -1 for the root) and the joint names.
export function buildFigure(parents, names) {
  if (figure) dancer.clear();
  const joints = [];
  const bones = [];
  for (let j = 0; j < parents.length; ++j) {
    const side = sideOf(names[j] || '');
    const sphere = new THREE.Mesh(names[j] === 'head' ? headGeometry : jointGeometry, materials[side]);
    sphere.castShadow = true;
    dancer.add(sphere);
    joints.push(sphere);
    if (parents[j] < 0) {
      bones.push(null);
      continue;
    }
    const bone = new THREE.Mesh(boneGeometry, materials[side]);
    bone.castShadow = true;
    dancer.add(bone);
    bones.push(bone);
  }
  figure = { parents, joints, bones };
}

const UP = new THREE.Vector3(0, 1, 0);
const tmpA = new THREE.Vector3();
const tmpB = new THREE.Vector3();
const tmpDir = new THREE.Vector3();
// Puts the figure in `pose` ((24, 3) floats).
export function showPose(pose) {
  if (!figure) return;
  const { parents, joints, bones } = figure;
  for (let j = 0; j < joints.length; ++j) {
    joints[j].position.set(pose[3 * j], pose[3 * j + 1], pose[3 * j + 2]);
  }
  for (let j = 0; j < bones.length; ++j) {
    const bone = bones[j];
    if (!bone) continue;
    tmpA.copy(joints[parents[j]].position);
    tmpB.copy(joints[j].position);
    tmpDir.subVectors(tmpB, tmpA);
    const length = tmpDir.length();
    bone.position.copy(tmpA);
    if (length > 1e-6) bone.quaternion.setFromUnitVectors(UP, tmpDir.divideScalar(length));
    bone.scale.set(1, Math.max(length, 1e-6), 1);
  }
  shownPose.set(pose.subarray ? pose.subarray(0, FLOATS_PER_FRAME) : pose);
}

// The pose last shown, as a plain array (the test hook).
export function shownPoseArray() {
  return Array.from(shownPose);
}

// The rest pose (T-pose) from a skeleton's parents and offsets: what stands there before a dance.
export function restPose(skeleton) {
  const offsets = skeleton.restOffsets;
  const pose = new Float32Array(FLOATS_PER_FRAME);
  for (let j = 0; j < skeleton.parents.length; ++j) {
    const p = skeleton.parents[j];
    for (let k = 0; k < 3; ++k) pose[3 * j + k] = (p >= 0 ? pose[3 * p + k] : 0) + offsets[3 * j + k];
  }
  return pose;
}

// Lift the figure so that the lowest joint of the first chunk touches the floor (the root starts
// at the origin, so the feet are below y = 0), and frame it: a person (about 1 m from the pelvis
// to a hand) gets the default view; a figure far larger (a model with random weights, other
// units) moves the camera back by as much, so it is still in view.
const DEFAULT_VIEW = new THREE.Vector3(1.9, 0.6, 2.9);  // camera - target
const DEFAULT_TARGET_HEIGHT = 0.95;
let viewScale = 1;
export function standOnFloor(frames, count) {
  let lowest = Infinity;
  let highest = -Infinity;
  let reach = 0;
  for (let f = 0; f < count; ++f) {
    const o = f * FLOATS_PER_FRAME;
    for (let j = 0; j < JOINTS; ++j) {
      const x = frames[o + 3 * j] - frames[o];
      const y = frames[o + 3 * j + 1];
      const z = frames[o + 3 * j + 2] - frames[o + 2];
      lowest = Math.min(lowest, y);
      highest = Math.max(highest, y);
      reach = Math.max(reach, Math.hypot(x, y - frames[o + 1], z));
    }
  }
  if (!Number.isFinite(lowest)) return;
  // The ankle and foot joints sit a few centimetres above the sole.
  dancer.position.y = -lowest + 0.03;
  const scale = reach > 2 ? reach : 1;
  if (scale === viewScale) return;
  viewScale = scale;
  controls.target.set(frames[0], DEFAULT_TARGET_HEIGHT * (scale > 1 ? (highest - lowest) / 1.7 : 1),
                      frames[2]);
  camera.position.copy(controls.target).addScaledVector(DEFAULT_VIEW, scale);
  camera.far = 100 * scale;
  camera.updateProjectionMatrix();
  controls.maxDistance = 15 * scale;
  scene.fog.near = 9 * scale;
  scene.fog.far = 24 * scale;
  floor.scale.setScalar(scale);
  const c = sun.shadow.camera;
  Object.assign(c, { left: -3 * scale, right: 3 * scale, top: 3 * scale, bottom: -3 * scale,
                     near: 0.5 * scale, far: 20 * scale });
  c.updateProjectionMatrix();
}

// Whether the pelvis is inside the camera's view (for the test hook).
const projected = new THREE.Vector3();
export function pelvisInView() {
  if (!figure) return false;
  figure.joints[0].getWorldPosition(projected).project(camera);
  return Math.abs(projected.x) < 1 && Math.abs(projected.y) < 1 && projected.z < 1;
}

function resize() {
  const { clientWidth: w, clientHeight: h } = viewport;
  if (w === 0 || h === 0) return;
  renderer.setSize(w, h, false);
  camera.aspect = w / h;
  camera.updateProjectionMatrix();
}
new ResizeObserver(resize).observe(viewport);
resize();

// A beat: the ring lights up (and fades over a quarter second).
export function flashBeatRing() {
  beatGlow = 1;
}

// Keeps the pelvis in view: moves the orbit's target and the camera together. Height only when
// the pelvis leaves a band around the target (jumps do not bob the view); faster when the dancer
// gets far from the target. `dt`: seconds since the last frame.
const followTarget = new THREE.Vector3();
function follow(dt) {
  const pelvis = figure.joints[0].getWorldPosition(projected);
  const band = 0.6 * viewScale;
  followTarget.set(pelvis.x, THREE.MathUtils.clamp(controls.target.y, pelvis.y - band,
                                                   pelvis.y + band), pelvis.z);
  const far = followTarget.distanceTo(controls.target) > 2 * viewScale;
  const step = followTarget.sub(controls.target).multiplyScalar(Math.min(1, dt * (far ? 10 : 3)));
  controls.target.add(step);
  camera.position.add(step);
  sun.position.set(controls.target.x + 3 * viewScale, 6 * viewScale,
                   controls.target.z + 4 * viewScale);
  sun.target.position.set(controls.target.x, 0, controls.target.z);
  // The floor goes along, by whole tiles: the grid stays put in the world, the edge never comes.
  floor.position.x = Math.round(controls.target.x / viewScale) * viewScale;
  floor.position.z = Math.round(controls.target.z / viewScale) * viewScale;
}

// Draws one frame: the ring under the dancer, the camera (following if asked), the picture.
export function render(dt, { followDancer }) {
  if (figure) {
    if (followDancer) follow(dt);
    beatRing.position.x = figure.joints[0].position.x;
    beatRing.position.z = figure.joints[0].position.z;
  }
  beatGlow = Math.max(0, beatGlow - dt * 4);
  beatRing.material.opacity = 0.85 * beatGlow;
  beatRing.scale.setScalar(viewScale * (1 + 0.25 * (1 - beatGlow)));
  controls.update();
  renderer.render(scene, camera);
}
