// The web viewer: streams POST v1/generate (NDJSON, one GenerateResponse a line) and plays the
// dance with the music while it arrives. The <audio> element is the clock: frame =
// floor(currentTime * 60), clamped to the frames received; when the generator falls behind, the
// music pauses until frames are buffered again.
import * as THREE from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';

const FPS = 60;
const JOINTS = 24;
const FLOATS_PER_FRAME = JOINTS * 3;
// After a stall, the music resumes once this many frames (0.5 s) are buffered ahead of it.
const RESUME_AHEAD_FRAMES = 30;

const $ = (id) => document.getElementById(id);
const ui = {
  form: $('controls'),
  file: $('audio-file'),
  fileName: $('file-name'),
  dropZone: $('drop-zone'),
  latency: $('latency-mode'),
  shift: $('shift'),
  startUp: $('start-code-up'),
  startDown: $('start-code-down'),
  temperature: $('temperature'),
  topK: $('top-k'),
  topP: $('top-p'),
  seed: $('seed'),
  token: $('token'),
  generate: $('generate'),
  stop: $('stop'),
  error: $('error'),
  modelInfo: $('model-info'),
  viewport: $('viewport'),
  canvas: $('scene'),
  status: $('status'),
  frameLabel: $('frame-label'),
  beatFlash: $('beat-flash'),
  audio: $('audio'),
  follow: $('follow'),
  progress: $('progress'),
  progressLabel: $('progress-label'),
  speedLabel: $('speed-label'),
  timelineReceived: $('timeline-received'),
  timelineBeats: $('timeline-beats'),
  timelineHead: $('timeline-head'),
  timings: $('timings'),
  glb: $('download-glb'),
  bvh: $('download-bvh'),
  npy: $('download-npy'),
};

// ---- The current run ----------------------------------------------------------------------

let file = null;
let audioUrl = null;
let modelInfo = null;
const run = {
  state: 'idle',  // idle | connecting | streaming | done | stopped | error
  error: null,
  header: null,
  summary: null,
  frames: new Float32Array(0),  // (capacity, 24, 3) metres, +y up
  framesReceived: 0,
  expectedFrames: 0,
  summaryFrames: 0,
  codesUp: [],
  codesDown: [],
  abort: null,
  startedAt: 0,
  firstChunkAt: 0,
  playRequestedAtFrames: -1,
  stalled: false,  // the music was paused by us, waiting for frames
  stalls: 0,
  beats: [],
};
let currentFrame = 0;
let renderedTime = 0;  // the clock's time currentFrame was chosen at
let renderedFrames = 0;
const renderedPose = new Float32Array(FLOATS_PER_FRAME);

function streaming() {
  return run.state === 'connecting' || run.state === 'streaming';
}

// ---- The clock: the audio element, or wall time when the browser cannot play the file -------

const clock = {
  useAudio: true,
  wallOffset: 0,
  wallStart: 0,
  wallRunning: false,
  time() {
    if (this.useAudio) return ui.audio.currentTime;
    return this.wallRunning ? this.wallOffset + (performance.now() - this.wallStart) / 1000
                            : this.wallOffset;
  },
  playing() {
    return this.useAudio ? !ui.audio.paused && !ui.audio.ended : this.wallRunning;
  },
  play() {
    if (!this.useAudio) {
      if (!this.wallRunning) {
        this.wallStart = performance.now();
        this.wallRunning = true;
      }
      return;
    }
    ui.audio.play().catch((e) => {
      if (e.name !== 'NotAllowedError') return;
      // No autoplay with sound before the page had a user gesture: play muted rather than not at all.
      ui.audio.muted = true;
      ui.audio.play().catch(() => {});
      setStatus('The browser muted the music: unmute it in the player below.');
    });
  },
  pause() {
    if (!this.useAudio) {
      this.wallOffset = this.time();
      this.wallRunning = false;
      return;
    }
    ui.audio.pause();
  },
  reset() {
    this.wallOffset = 0;
    this.wallRunning = false;
    if (this.useAudio) {
      ui.audio.pause();
      ui.audio.currentTime = 0;
    }
  },
};

ui.audio.addEventListener('error', () => {
  if (!ui.audio.getAttribute('src')) return;
  const wasPlaying = clock.wallRunning;
  clock.useAudio = false;
  if (streaming() || run.framesReceived > 0) {
    clock.wallOffset = 0;
    if (!wasPlaying && run.framesReceived > 0) clock.play();
  }
  setStatus('This browser cannot play the file, so the dance plays without music.');
});

// ---- 3D scene -----------------------------------------------------------------------------

const renderer = new THREE.WebGLRenderer({ canvas: ui.canvas, antialias: true });
renderer.setPixelRatio(Math.min(window.devicePixelRatio || 1, 2));
renderer.shadowMap.enabled = true;
renderer.shadowMap.type = THREE.PCFShadowMap;

const scene = new THREE.Scene();
scene.background = new THREE.Color(0x151821);
scene.fog = new THREE.Fog(0x151821, 9, 24);

const camera = new THREE.PerspectiveCamera(45, 1, 0.05, 100);
const controls = new OrbitControls(camera, ui.canvas);
controls.target.set(0, 0.95, 0);
camera.position.set(1.9, 1.55, 2.9);
controls.enableDamping = true;
controls.minDistance = 0.8;
controls.maxDistance = 15;
controls.maxPolarAngle = Math.PI * 0.495;  // stay above the floor
controls.listenToKeyEvents(ui.canvas);      // arrows pan; shift/ctrl + arrows orbit
ui.canvas.tabIndex = 0;

scene.add(new THREE.HemisphereLight(0xdfe8ff, 0x30281f, 1.6));
const sun = new THREE.DirectionalLight(0xffffff, 2.2);
sun.position.set(3, 6, 4);
sun.castShadow = true;
sun.shadow.mapSize.set(1024, 1024);
Object.assign(sun.shadow.camera, { left: -3, right: 3, top: 3, bottom: -3, near: 0.5, far: 20 });
scene.add(sun, sun.target);

// The floor with a grid of 1 m squares (0.5 m fine lines), drawn into its texture: line
// primitives that cross the near plane are clipped badly by some software renderers.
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
const FLOOR_METRES = 60;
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

// The figure: a sphere per joint, a cylinder per bone; left side warm, right side cool.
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

function buildFigure(parents, names) {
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
function posePositions(pose) {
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
  renderedPose.set(pose.subarray ? pose.subarray(0, FLOATS_PER_FRAME) : pose);
}

// The rest pose (T-pose) from a skeleton's parents and offsets: what stands there before a dance.
function restPose(skeleton) {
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
function standOnFloor(frames, count) {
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
function pelvisInView() {
  if (!figure) return false;
  figure.joints[0].getWorldPosition(projected).project(camera);
  return Math.abs(projected.x) < 1 && Math.abs(projected.y) < 1 && projected.z < 1;
}

function resize() {
  const { clientWidth: w, clientHeight: h } = ui.viewport;
  if (w === 0 || h === 0) return;
  renderer.setSize(w, h, false);
  camera.aspect = w / h;
  camera.updateProjectionMatrix();
}
new ResizeObserver(resize).observe(ui.viewport);
resize();

// ---- Playback -----------------------------------------------------------------------------

let lastBeatTime = 0;
let beatGlow = 0;
let lastTick = performance.now();
const followTarget = new THREE.Vector3();

function tick(now) {
  const dt = Math.min(Math.max((now - lastTick) / 1000, 0), 0.1);
  lastTick = now;
  if (run.framesReceived > 0 && figure) {
    const time = clock.time();
    const wanted = Math.max(0, Math.floor(time * FPS));
    if (streaming() && clock.playing() && wanted >= run.framesReceived) {
      clock.pause();  // the generator is behind the music
      run.stalled = true;
      run.stalls += 1;
      setStatus('Waiting for the generator…');
    }
    if (run.stalled && (!streaming() || run.framesReceived - wanted >= RESUME_AHEAD_FRAMES)) {
      run.stalled = false;
      clock.play();
      setStatus(streaming() ? 'Dancing while the rest is generated…' : statusAfterRun());
    }
    currentFrame = Math.min(wanted, run.framesReceived - 1);
    renderedTime = time;
    const pose = run.frames.subarray(currentFrame * FLOATS_PER_FRAME,
                                     (currentFrame + 1) * FLOATS_PER_FRAME);
    posePositions(pose);
    renderedFrames += 1;
    ui.frameLabel.textContent = `frame ${currentFrame} · ${time.toFixed(2)} s`;
    // Beats passed since the last tick (not when jumping: a seek is no beat).
    if (time > lastBeatTime && time - lastBeatTime < 0.5) {
      for (const beat of run.beats) {
        if (beat > lastBeatTime && beat <= time) {
          beatGlow = 1;
          ui.beatFlash.classList.remove('on');
          void ui.beatFlash.offsetWidth;  // restart the CSS animation
          ui.beatFlash.classList.add('on');
        }
      }
    }
    lastBeatTime = time;
    updateTimeline(time);
    if (ui.follow.checked) {
      // Keep the pelvis in view: move the orbit's target and the camera together.
      // Height only when the pelvis leaves a band around the target (jumps do not bob the view);
      // faster when the dancer gets far from the target.
      const pelvis = figure.joints[0].getWorldPosition(projected);
      const band = 0.6 * viewScale;
      followTarget.set(pelvis.x, THREE.MathUtils.clamp(controls.target.y, pelvis.y - band,
                                                       pelvis.y + band), pelvis.z);
      const far = followTarget.distanceTo(controls.target) > 2 * viewScale;
      const step = followTarget.sub(controls.target).multiplyScalar(Math.min(1, dt * (far ? 10 : 3)));
      controls.target.add(step);
      camera.position.add(step);
    }
    beatRing.position.x = figure.joints[0].position.x;
    beatRing.position.z = figure.joints[0].position.z;
    sun.position.set(controls.target.x + 3 * viewScale, 6 * viewScale,
                     controls.target.z + 4 * viewScale);
    sun.target.position.set(controls.target.x, 0, controls.target.z);
    // The floor goes along, by whole tiles: the grid stays put in the world, the edge never comes.
    floor.position.x = Math.round(controls.target.x / viewScale) * viewScale;
    floor.position.z = Math.round(controls.target.z / viewScale) * viewScale;
  }
  beatGlow = Math.max(0, beatGlow - dt * 4);
  beatRing.material.opacity = 0.85 * beatGlow;
  beatRing.scale.setScalar(viewScale * (1 + 0.25 * (1 - beatGlow)));
  controls.update();
  renderer.render(scene, camera);
  requestAnimationFrame(tick);
}
requestAnimationFrame(tick);

function totalFrames() {
  return run.summaryFrames || run.expectedFrames || run.framesReceived || 1;
}

function updateTimeline(time) {
  const total = totalFrames();
  ui.timelineHead.style.left = `${Math.min(100, (100 * time * FPS) / total)}%`;
}

function updateProgress() {
  const total = run.summaryFrames || run.expectedFrames;
  ui.progressLabel.textContent = total
    ? `Frames received: ${run.framesReceived} / ${total}`
    : `Frames received: ${run.framesReceived}`;
  ui.progress.max = total || 1;
  ui.progress.value = total ? run.framesReceived : 0;
  ui.timelineReceived.style.width = `${Math.min(100, (100 * run.framesReceived) / totalFrames())}%`;
  if (run.framesReceived > 0 && run.startedAt) {
    const seconds = (performance.now() - run.startedAt) / 1000;
    const speed = run.framesReceived / FPS / seconds;
    ui.speedLabel.textContent = `${speed.toFixed(1)}× real time (as received here)`;
  }
}

function drawBeats() {
  ui.timelineBeats.replaceChildren();
  const total = totalFrames();
  for (const beat of run.beats) {
    const mark = document.createElement('span');
    mark.style.left = `${Math.min(100, (100 * beat * FPS) / total)}%`;
    ui.timelineBeats.append(mark);
  }
}

// ---- Streaming ----------------------------------------------------------------------------

function optionsQuery() {
  const params = new URLSearchParams();
  const number = (input, name, label) => {
    if (input.validity.badInput) throw new Error(`${label}: not a number`);
    const value = input.value.trim();
    if (value !== '' && Number(value) !== 0) params.set(name, value);
  };
  number(ui.shift, 'shift', 'Window shift');
  if (ui.latency.value) params.set('latency_mode', ui.latency.value);
  // Start codes: empty = the model's; 0 is a valid code, so it is sent.
  for (const [input, name, label] of [[ui.startUp, 'start_code_up', 'Start code, upper body'],
                                      [ui.startDown, 'start_code_down', 'Start code, lower body']]) {
    if (input.validity.badInput) throw new Error(`${label}: not a number`);
    if (input.value.trim() !== '') params.set(name, input.value.trim());
  }
  number(ui.temperature, 'temperature', 'Temperature');
  number(ui.topK, 'top_k', 'Top-k');
  number(ui.topP, 'top_p', 'Top-p');
  const seed = ui.seed.value.trim();
  if (seed !== '') params.set('seed', seed);
  return params;
}

function authHeaders() {
  const token = ui.token.value.trim();
  return token ? { Authorization: `Bearer ${token}` } : {};
}

// The API's error body {"error": {"code", "message"}} as one line for people.
async function errorFromResponse(response) {
  let text = '';
  try {
    text = await response.text();
    const body = JSON.parse(text);
    if (body && body.error) return describeError(body.error, response.status);
  } catch (e) {
    // not JSON: show the text
  }
  return `HTTP ${response.status} ${response.statusText}${text ? `: ${text.slice(0, 300)}` : ''}`;
}

function describeError(error, status) {
  const code = error.code || 'ERROR';
  let text = `${code}: ${error.message || 'no message'}`;
  if (status === 401 || code === 'UNAUTHENTICATED') text += ' (set the bearer token under “Server access”)';
  if (status === 429 || code === 'RESOURCE_EXHAUSTED') text += ' (the server is busy: try again in a moment)';
  return text;
}

function resetRun() {
  Object.assign(run, {
    state: 'connecting', error: null, header: null, summary: null, framesReceived: 0,
    expectedFrames: 0, summaryFrames: 0, codesUp: [], codesDown: [], startedAt: performance.now(),
    firstChunkAt: 0, playRequestedAtFrames: -1, stalled: false, stalls: 0, beats: [],
  });
  currentFrame = 0;
  renderedTime = 0;
  lastBeatTime = 0;
  drawBeats();
  updateProgress();
  ui.speedLabel.textContent = '';
  ui.timings.replaceChildren(row('Frames', '–'));
  setDownloads(false);
  hideError();
}

async function generate() {
  if (!file || streaming()) return;
  let params;
  try {
    params = optionsQuery();
  } catch (e) {
    showError(e.message);
    return;
  }
  resetRun();
  // The music plays from the same file the server dances to.
  if (audioUrl) URL.revokeObjectURL(audioUrl);
  audioUrl = URL.createObjectURL(file);
  clock.useAudio = true;
  ui.audio.muted = false;
  ui.audio.src = audioUrl;
  clock.reset();
  const controller = new AbortController();
  run.abort = controller;
  setBusy(true);
  setStatus('Sending the music…');
  try {
    const query = params.toString();
    const response = await fetch(`v1/generate${query ? `?${query}` : ''}`, {
      method: 'POST',
      body: file,
      headers: { 'Content-Type': file.type || 'application/octet-stream', ...authHeaders() },
      signal: controller.signal,
    });
    if (!response.ok) {
      fail(await errorFromResponse(response));
      return;
    }
    setStatus('Extracting the music’s features…');
    const reader = response.body.pipeThrough(new TextDecoderStream()).getReader();
    let buffer = '';
    for (;;) {
      const { value, done } = await reader.read();
      if (done) break;
      buffer += value;
      let start = 0;
      let newline;
      while ((newline = buffer.indexOf('\n', start)) >= 0) {
        const line = buffer.slice(start, newline).trim();
        start = newline + 1;
        if (line) handleMessage(JSON.parse(line));
        if (run.state === 'error' || run.state === 'stopped') {
          controller.abort();  // ends the call: the server cancels the generation
          return;
        }
      }
      buffer = buffer.slice(start);
    }
    if (buffer.trim()) handleMessage(JSON.parse(buffer));
    if (streaming()) fail('The stream ended before its summary (connection lost?).');
  } catch (e) {
    if (run.state === 'stopped' || run.state === 'done') return;
    if (e.name === 'AbortError') return;
    fail(e instanceof SyntaxError ? `Bad line from the server: ${e.message}`
                                  : `Could not reach the server: ${e.message}`);
  } finally {
    run.abort = null;
    setBusy(false);
  }
}

function handleMessage(message) {
  if (message.error) {
    fail(describeError(message.error));
  } else if (message.header) {
    onHeader(message.header);
  } else if (message.motion) {
    onMotion(message.motion);
  } else if (message.summary) {
    onSummary(message.summary);
  }
}

function onHeader(header) {
  run.header = header;
  run.expectedFrames = Number(header.expectedFrames || 0);
  const skeleton = header.skeleton || (modelInfo && modelInfo.skeleton);
  const parents = skeleton && skeleton.parents;
  if (!parents || parents.length !== JOINTS) {
    fail(`The stream's header has no 24-joint skeleton (parents: ${parents ? parents.length : 'none'}).`);
    return;
  }
  buildFigure(parents, header.jointNames || skeleton.jointNames || []);
  run.frames = new Float32Array(Math.max(run.expectedFrames, 8 * 60) * FLOATS_PER_FRAME);
  run.state = 'streaming';
  updateProgress();
}

function onMotion(motion) {
  if (!run.header) {
    fail('A motion chunk came before the header.');
    return;
  }
  const first = Number(motion.firstFrame || 0);
  const count = Number(motion.numFrames || 0);
  const joints = motion.joints || [];
  if (first !== run.framesReceived) {
    fail(`Frames out of order: expected frame ${run.framesReceived}, got ${first}.`);
    return;
  }
  if (joints.length !== count * FLOATS_PER_FRAME) {
    fail(`A motion chunk of ${count} frames has ${joints.length} joint values (want ${count * FLOATS_PER_FRAME}).`);
    return;
  }
  const needed = (first + count) * FLOATS_PER_FRAME;
  if (needed > run.frames.length) {
    const grown = new Float32Array(Math.max(needed, run.frames.length * 2));
    grown.set(run.frames.subarray(0, run.framesReceived * FLOATS_PER_FRAME));
    run.frames = grown;
  }
  run.frames.set(joints, first * FLOATS_PER_FRAME);
  run.framesReceived += count;
  for (const code of motion.codesUp || []) run.codesUp.push(code);
  for (const code of motion.codesDown || []) run.codesDown.push(code);
  if (first === 0 && count > 0) {
    // The first chunk: the dance starts now, with the music from frame 0.
    run.firstChunkAt = performance.now();
    standOnFloor(run.frames, count);
    run.playRequestedAtFrames = run.framesReceived;
    clock.play();
    setStatus('Dancing while the rest is generated…');
    if (window.matchMedia('(max-width: 900px)').matches) {
      ui.viewport.scrollIntoView({ behavior: 'smooth', block: 'start' });
    }
  }
  updateProgress();
}

function onSummary(summary) {
  run.summary = summary;
  run.summaryFrames = Number(summary.frames || 0);
  run.beats = (summary.beatTimesSeconds || []).map(Number).sort((a, b) => a - b);
  if (run.summaryFrames !== run.framesReceived) {
    fail(`The summary says ${run.summaryFrames} frames, but ${run.framesReceived} arrived.`);
    return;
  }
  run.state = 'done';
  updateProgress();
  drawBeats();
  showSummary(summary);
  setDownloads(run.framesReceived > 0);
  if (!run.stalled) setStatus(statusAfterRun());
}

function statusAfterRun() {
  if (run.state === 'done') {
    return `Done: ${run.summaryFrames} frames (${(run.summaryFrames / FPS).toFixed(1)} s). Replay with the player below.`;
  }
  if (run.state === 'stopped') return `Stopped after ${run.framesReceived} frames.`;
  return '';
}

function stop() {
  if (!streaming()) return;
  run.state = 'stopped';
  if (run.abort) run.abort.abort();
  setDownloads(run.framesReceived > 0);
  setStatus(statusAfterRun());
}

function fail(message) {
  run.state = 'error';
  run.error = message;
  if (run.abort) run.abort.abort();
  showError(message);
  setStatus(run.framesReceived > 0 ? `Stopped by an error after ${run.framesReceived} frames.`
                                   : 'No dance: see the error.');
  setDownloads(run.framesReceived > 0 && run.codesUp.length === run.codesDown.length);
}

// ---- Summary and downloads ----------------------------------------------------------------

function row(name, value) {
  const div = document.createElement('div');
  const dt = document.createElement('dt');
  const dd = document.createElement('dd');
  dt.textContent = name;
  dd.textContent = value;
  div.append(dt, dd);
  return div;
}

function showSummary(summary) {
  const t = summary.timings || {};
  const s = (x) => `${Number(x || 0).toFixed(3)} s`;
  ui.timings.replaceChildren(
    row('Frames', `${summary.frames} (${(Number(summary.frames) / FPS).toFixed(1)} s at 60 fps)`),
    row('Codes', `${summary.codes || 0} per body half`),
    row('Tempo', summary.bpm ? `${Number(summary.bpm).toFixed(1)} BPM, ${run.beats.length} beats` : `${run.beats.length} beats`),
    row('Features', s(t.featurizeSeconds)),
    row('First frame after', s(t.timeToFirstFrameSeconds)),
    row('Generation', s(t.generationSeconds)),
    row('Total', s(t.totalSeconds)),
    row('Queue wait', s(t.queueWaitSeconds)),
    row('Model steps', `${t.steps || 0}, mean batch ${Number(t.meanBatchSize || 0).toFixed(2)}`));
}

function setDownloads(enabled) {
  for (const button of [ui.glb, ui.bvh, ui.npy]) button.disabled = !enabled;
}

function baseName() {
  const name = file ? file.name.replace(/\.[^.]+$/, '') : 'dance';
  return `${name || 'dance'}-bailando`;
}

function save(blob, name) {
  const url = URL.createObjectURL(blob);
  const link = document.createElement('a');
  link.href = url;
  link.download = name;
  document.body.append(link);
  link.click();
  link.remove();
  setTimeout(() => URL.revokeObjectURL(url), 10000);
}

async function exportDance(format, button) {
  const label = button.textContent;
  button.disabled = true;
  button.textContent = 'Exporting…';
  hideError();
  try {
    // The codes give the offline decode (what a later GenerateFromAudio call gives); a stream
    // without codes sends its joints.
    const body = run.codesUp.length > 0 && run.codesUp.length === run.codesDown.length
      ? { codesUp: run.codesUp, codesDown: run.codesDown }
      : { joints: Array.from(run.frames.subarray(0, run.framesReceived * FLOATS_PER_FRAME)) };
    const response = await fetch(`v1/export?format=${format}`, {
      method: 'POST',
      headers: { 'Content-Type': 'application/json', ...authHeaders() },
      body: JSON.stringify(body),
    });
    if (!response.ok) {
      showError(`Export to .${format}: ${await errorFromResponse(response)}`);
      return;
    }
    save(await response.blob(), `${baseName()}.${format}`);
  } catch (e) {
    showError(`Export to .${format}: ${e.message}`);
  } finally {
    button.textContent = label;
    button.disabled = streaming() || run.framesReceived === 0;
  }
}

// NPY format 1.0: magic, version, a little-endian uint16 header length, a Python dict literal
// padded with spaces to a multiple of 64 bytes (newline last), then the data, C order.
function npyBlob(values, shape) {
  const dict = `{'descr': '<f4', 'fortran_order': False, 'shape': (${shape.join(', ')}), }`;
  const unpadded = 10 + dict.length + 1;
  const header = `${dict}${' '.repeat((64 - (unpadded % 64)) % 64)}\n`;
  const bytes = new Uint8Array(10 + header.length + values.length * 4);
  bytes.set([0x93, 0x4e, 0x55, 0x4d, 0x50, 0x59, 1, 0]);  // \x93NUMPY 1.0
  const view = new DataView(bytes.buffer);
  view.setUint16(8, header.length, true);
  for (let i = 0; i < header.length; ++i) bytes[10 + i] = header.charCodeAt(i);
  const offset = 10 + header.length;
  for (let i = 0; i < values.length; ++i) view.setFloat32(offset + 4 * i, values[i], true);
  return new Blob([bytes], { type: 'application/octet-stream' });
}

ui.glb.addEventListener('click', () => exportDance('glb', ui.glb));
ui.bvh.addEventListener('click', () => exportDance('bvh', ui.bvh));
ui.npy.addEventListener('click', () => {
  const n = run.framesReceived;
  save(npyBlob(run.frames.subarray(0, n * FLOATS_PER_FRAME), [n, JOINTS, 3]), `${baseName()}.npy`);
});

// ---- Page state ---------------------------------------------------------------------------

function setStatus(text) {
  ui.status.textContent = text;
}

function showError(text) {
  ui.error.textContent = text;
  ui.error.hidden = false;
}

function hideError() {
  ui.error.hidden = true;
  ui.error.textContent = '';
}

function setBusy(busy) {
  ui.generate.disabled = busy || !file;
  ui.stop.disabled = !busy;
  ui.file.disabled = busy;
}

function chooseFile(chosen) {
  if (!chosen) return;
  if (streaming()) return;
  file = chosen;
  const kb = (chosen.size / 1024).toFixed(0);
  ui.fileName.textContent = `${kb} KB, ready`;
  ui.generate.disabled = false;
  setStatus('Press “Generate and play”.');
}

ui.file.addEventListener('change', () => chooseFile(ui.file.files[0]));
ui.form.addEventListener('submit', (event) => {
  event.preventDefault();
  generate();
});
ui.stop.addEventListener('click', stop);
ui.token.addEventListener('change', () => loadModelInfo());

// Dropping a file anywhere on the page chooses it (and keeps the browser from opening it).
for (const type of ['dragenter', 'dragover']) {
  window.addEventListener(type, (event) => {
    event.preventDefault();
    ui.dropZone.classList.add('dragging');
  });
}
window.addEventListener('dragleave', (event) => {
  if (event.relatedTarget === null) ui.dropZone.classList.remove('dragging');
});
window.addEventListener('drop', (event) => {
  event.preventDefault();
  ui.dropZone.classList.remove('dragging');
  const dropped = event.dataTransfer && event.dataTransfer.files[0];
  if (!dropped || streaming()) return;
  ui.file.files = event.dataTransfer.files;  // the input shows the dropped file's name
  chooseFile(dropped);
});

async function loadModelInfo() {
  try {
    const response = await fetch('v1/model', { headers: authHeaders() });
    if (!response.ok) {
      ui.modelInfo.textContent = `Model info: ${await errorFromResponse(response)}`;
      return;
    }
    modelInfo = await response.json();
  } catch (e) {
    ui.modelInfo.textContent = `The server does not answer: ${e.message}`;
    return;
  }
  const params = Number(modelInfo.numParameters || 0);
  ui.modelInfo.textContent = [
    `Model ${modelInfo.name || '(unnamed)'}`,
    params ? `${(params / 1e6).toFixed(params < 1e6 ? 2 : 1)} M parameters` : '',
    modelInfo.serverVersion ? `server ${modelInfo.serverVersion}` : '',
  ].filter(Boolean).join(' · ');
  const up = Number(modelInfo.codebookSizeUp || 0);
  const down = Number(modelInfo.codebookSizeDown || 0);
  if (up) ui.startUp.max = String(up - 1);
  if (down) ui.startDown.max = String(down - 1);
  ui.startUp.placeholder = `default ${modelInfo.defaultStartCodeUp || 0}`;
  ui.startDown.placeholder = `default ${modelInfo.defaultStartCodeDown || 0}`;
  const block = Number(modelInfo.blockSize || 0);
  if (block) ui.shift.max = String(block - 1);
  const skeleton = modelInfo.skeleton;
  if (!figure && skeleton && skeleton.parents && skeleton.restOffsets &&
      skeleton.parents.length === JOINTS && skeleton.restOffsets.length === FLOATS_PER_FRAME) {
    buildFigure(skeleton.parents, skeleton.jointNames || []);
    const pose = restPose(skeleton);
    posePositions(pose);
    standOnFloor(pose, 1);
  }
}

loadModelInfo();

// Read-only state for tests and the curious (tests/web).
window.bailandoViewer = Object.freeze({
  get state() { return run.state; },
  get error() { return run.error; },
  get framesReceived() { return run.framesReceived; },
  get expectedFrames() { return run.expectedFrames; },
  get summaryFrames() { return run.summaryFrames; },
  get currentFrame() { return currentFrame; },
  get renderedTime() { return renderedTime; },
  get renderedFrames() { return renderedFrames; },
  get dancerInView() { return pelvisInView(); },
  get audioTime() { return clock.time(); },
  get playing() { return clock.playing(); },
  get playRequestedAtFrames() { return run.playRequestedAtFrames; },
  get beats() { return run.beats.length; },
  get stalls() { return run.stalls; },
  // The effective options the stream's header reports.
  get header() {
    const h = run.header || {};
    return {
      shift: h.shift || 0, latencyMode: h.latencyMode || 'LATENCY_MODE_UNSPECIFIED',
      startCodeUp: h.startCodeUp || '0', startCodeDown: h.startCodeDown || '0',
      temperature: h.temperature || 0, topK: h.topK || 0, topP: h.topP || 0, seed: h.seed || '0',
    };
  },
  get codes() { return run.codesUp.length; },
  renderedPose() { return Array.from(renderedPose); },
});
