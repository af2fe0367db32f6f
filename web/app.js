// The web viewer's page: the form, the current take and the playback loop. A file is sent to POST
// v1/generate and danced while the rest arrives, with the <audio> element as the clock (the music
// pauses when the generator falls behind). A live take (the microphone, or a file the page plays)
// streams PCM over the v1/live WebSocket as it sounds; the dancer follows the music by the
// stream's measured delay. Modules: scene.js (3D and the figure), clock.js, protocol.js (both
// transports), capture.js (+ pcm-worklet.js), dance.js (a take), downloads.js.
import { FileClock, LiveClock } from './clock.js';
import { PcmCapture } from './capture.js';
import { FPS, FLOATS_PER_FRAME, JOINTS, StreamError, Take } from './dance.js';
import { saveExport, saveNpy } from './downloads.js';
import {
  authHeaders, describeError, errorFromResponse, HttpError, LiveSocket, streamGenerate,
} from './protocol.js';
import * as stage from './scene.js';

// After a stall, the music resumes once this many frames (0.5 s) are buffered ahead of it.
const RESUME_AHEAD_FRAMES = 30;
// A live take's dancer runs this much behind its first chunk's delay, so that later chunks,
// which may come a little later, are there in time.
const LIVE_DELAY_MARGIN_SECONDS = 0.15;

const $ = (id) => document.getElementById(id);
const ui = {
  form: $('controls'),
  source: $('source'),
  delayPlaybackRow: $('delay-playback-row'),
  delayPlayback: $('delay-playback'),
  file: $('audio-file'),
  fileName: $('file-name'),
  dropZone: $('drop-zone'),
  latency: $('latency-mode'),
  cleanup: $('cleanup'),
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
  status: $('status'),
  frameLabel: $('frame-label'),
  beatFlash: $('beat-flash'),
  audio: $('audio'),
  follow: $('follow'),
  progress: $('progress'),
  progressLabel: $('progress-label'),
  speedLabel: $('speed-label'),
  liveDelay: $('live-delay'),
  timelineReceived: $('timeline-received'),
  timelineBeats: $('timeline-beats'),
  timelineHead: $('timeline-head'),
  timings: $('timings'),
  glb: $('download-glb'),
  bvh: $('download-bvh'),
  npy: $('download-npy'),
};

// ---- The current take ---------------------------------------------------------------------

let file = null;
let audioUrl = null;
let modelInfo = null;
let take = new Take();
take.state = 'idle';
// How it is being played: the file's clock, or a live take's capture, socket and clock.
const fileClock = new FileClock(ui.audio, {
  onMuted: () => setStatus('The browser muted the music: unmute it in the player below.'),
});
let live = null;  // {capture, socket, clock, musicEnded}
let abort = null;  // the NDJSON request's AbortController
const playback = {
  currentFrame: 0,
  renderedTime: 0,  // the clock's time currentFrame was chosen at
  renderedFrames: 0,
  playRequestedAtFrames: -1,
  stalled: false,  // the music was paused by us, waiting for frames
  stalls: 0,
  lastBeatTime: 0,
  beatFlashes: 0,
};

function clock() {
  return live ? live.clock : fileClock;
}

ui.audio.addEventListener('error', () => {
  if (!ui.audio.getAttribute('src') || live) return;
  fileClock.fallBackToWallTime(take.framesReceived > 0);
  setStatus('This browser cannot play the file, so the dance plays without music.');
});

// ---- Playback -----------------------------------------------------------------------------

let lastTick = performance.now();

function tick(now) {
  const dt = Math.min(Math.max((now - lastTick) / 1000, 0), 0.1);
  lastTick = now;
  const dancing = take.framesReceived > 0 && stage.hasFigure();
  if (dancing) {
    const time = clock().time();
    const wanted = Math.max(0, Math.floor(time * FPS));
    if (live) {
      // Live music does not wait: a frame not there yet is a stall; the dancer holds the last.
      if (take.streaming() && live.clock.playing() && wanted >= take.framesReceived) {
        if (!playback.stalled) playback.stalls += 1;
        playback.stalled = true;
      } else {
        playback.stalled = false;
      }
    } else {
      if (take.streaming() && fileClock.playing() && wanted >= take.framesReceived) {
        fileClock.pause();  // the generator is behind the music
        playback.stalled = true;
        playback.stalls += 1;
        setStatus('Waiting for the generator…');
      }
      if (playback.stalled &&
          (!take.streaming() || take.framesReceived - wanted >= RESUME_AHEAD_FRAMES)) {
        playback.stalled = false;
        fileClock.play();
        setStatus(take.streaming() ? 'Dancing while the rest is generated…' : statusAfterTake());
      }
    }
    playback.currentFrame = Math.min(wanted, take.framesReceived - 1);
    playback.renderedTime = time;
    stage.showPose(take.pose(playback.currentFrame));
    playback.renderedFrames += 1;
    ui.frameLabel.textContent = `frame ${playback.currentFrame} · ${time.toFixed(2)} s`;
    flashPassedBeats(time);
    updateTimeline(time);
  }
  stage.render(dt, { followDancer: dancing && ui.follow.checked });
  requestAnimationFrame(tick);
}
requestAnimationFrame(tick);

// Beats passed since the last tick (not when jumping in a file: a seek is no beat; a live clock
// never jumps, however slowly the page draws); live, also the beats predicted from the committed
// ones (which come a period late).
function flashPassedBeats(time) {
  const last = playback.lastBeatTime;
  if (time > last && (live || time - last < 0.5)) {
    for (const beat of [...take.beats.slice(-8), ...take.predictedBeats()]) {
      if (beat > last && beat <= time) {
        playback.beatFlashes += 1;
        stage.flashBeatRing();
        ui.beatFlash.classList.remove('on');
        void ui.beatFlash.offsetWidth;  // restart the CSS animation
        ui.beatFlash.classList.add('on');
      }
    }
  }
  playback.lastBeatTime = time;
}

function totalFrames() {
  return take.summaryFrames || take.expectedFrames || take.framesReceived || 1;
}

function updateTimeline(time) {
  ui.timelineHead.style.left = `${Math.min(100, (100 * time * FPS) / totalFrames())}%`;
}

function updateProgress() {
  const total = take.summaryFrames || take.expectedFrames;
  ui.progressLabel.textContent = total
    ? `Frames received: ${take.framesReceived} / ${total}`
    : `Frames received: ${take.framesReceived}`;
  ui.progress.max = total || 1;
  ui.progress.value = total ? take.framesReceived : 0;
  ui.timelineReceived.style.width = `${Math.min(100, (100 * take.framesReceived) / totalFrames())}%`;
  if (take.framesReceived > 0 && !take.live) {
    const seconds = (performance.now() - take.startedAt) / 1000;
    const speed = take.framesReceived / FPS / seconds;
    ui.speedLabel.textContent = `${speed.toFixed(1)}× real time (as received here)`;
  }
  if (take.live) showLiveDelay();
}

// The measured delay: from the moment a chunk's first frame's music was captured to the moment
// the chunk arrived.
function showLiveDelay() {
  const stats = take.delayStats();
  ui.liveDelay.hidden = false;
  if (!stats) {
    ui.liveDelay.textContent = 'Live delay: waiting for the first frames…';
    return;
  }
  const s = (x) => `${x.toFixed(2)} s`;
  const behind = live && live.clock.delay !== null ? `; the dancer is ${s(live.clock.delay)} behind the music` : '';
  ui.liveDelay.textContent =
    `Live delay ${s(stats.latest)} (median ${s(stats.median)}, max ${s(stats.max)})${behind}`;
}

function drawBeats() {
  ui.timelineBeats.replaceChildren();
  const total = totalFrames();
  for (const beat of take.beats) {
    const mark = document.createElement('span');
    mark.style.left = `${Math.min(100, (100 * beat * FPS) / total)}%`;
    ui.timelineBeats.append(mark);
  }
}

// ---- Options ------------------------------------------------------------------------------

// GenerateOptions from the form, as JSON (field names of the JSON mapping).
function formOptions() {
  const options = {};
  const number = (input, name, label) => {
    if (input.validity.badInput) throw new Error(`${label}: not a number`);
    const value = input.value.trim();
    if (value !== '' && Number(value) !== 0) options[name] = Number(value);
  };
  number(ui.shift, 'shift', 'Window shift');
  if (ui.latency.value) options.latencyMode = ui.latency.value;
  if (ui.cleanup.value) options.output = { cleanup: ui.cleanup.value };
  // Start codes: empty = the model's; 0 is a valid code, so it is sent.
  for (const [input, name, label] of [[ui.startUp, 'startCodeUp', 'Start code, upper body'],
                                      [ui.startDown, 'startCodeDown', 'Start code, lower body']]) {
    if (input.validity.badInput) throw new Error(`${label}: not a number`);
    if (input.value.trim() !== '') options[name] = input.value.trim();
  }
  number(ui.temperature, 'temperature', 'Temperature');
  number(ui.topK, 'topK', 'Top-k');
  // Top-p: empty = unset (the server's 1, every code); 0 is not "unset" but out of range, so any
  // value typed is sent and the server's error names it.
  if (ui.topP.validity.badInput) throw new Error('Top-p: not a number');
  if (ui.topP.value.trim() !== '') options.topP = Number(ui.topP.value.trim());
  const seed = ui.seed.value.trim();
  if (seed !== '') options.seed = seed;
  return options;
}

// formOptions(), or null after showing why the form cannot be read.
function readFormOptions() {
  try {
    return formOptions();
  } catch (e) {
    showError(e.message);
    return null;
  }
}

// The same options as v1/generate's query parameters.
function optionsQuery(options) {
  const params = new URLSearchParams();
  for (const [name, value] of Object.entries(options)) {
    if (name === 'output') {
      for (const [field, v] of Object.entries(value)) params.set(`output.${field}`, String(v));
    } else {
      params.set(name, String(value));
    }
  }
  return params.toString();
}

function token() {
  return ui.token.value.trim();
}

function liveSource() {
  return ui.source.value !== 'file';
}

// ---- A take -------------------------------------------------------------------------------

function startTake(isLive) {
  if (!isLive) live = null;
  take = new Take({ live: isLive });
  Object.assign(playback, {
    currentFrame: 0, renderedTime: 0, playRequestedAtFrames: -1, stalled: false, stalls: 0,
    lastBeatTime: 0, beatFlashes: 0,
  });
  drawBeats();
  updateProgress();
  ui.speedLabel.textContent = '';
  ui.liveDelay.hidden = !isLive;
  ui.audio.hidden = isLive;  // a live take's music is not in the player
  ui.timings.replaceChildren(row('Frames', '–'));
  setDownloads(false);
  hideError();
}

async function generate() {
  if (take.streaming()) return;
  if (liveSource()) return startLive();
  if (!file) return;
  const options = readFormOptions();
  if (!options) return;
  startTake(false);
  // The music plays from the same file the server dances to.
  if (audioUrl) URL.revokeObjectURL(audioUrl);
  audioUrl = URL.createObjectURL(file);
  fileClock.useAudio = true;
  ui.audio.muted = false;
  ui.audio.src = audioUrl;
  fileClock.reset();
  const controller = new AbortController();
  abort = controller;
  setBusy(true);
  setStatus('Sending the music…');
  try {
    await streamGenerate({
      file, query: optionsQuery(options), token: token(), signal: controller.signal,
      onMessage: (message) => {
        if (take.state === 'connecting') setStatus('Extracting the music’s features…');
        onMessage(message);
        if (take.state === 'error' || take.state === 'stopped') {
          controller.abort();  // ends the call: the server cancels the generation
          return false;
        }
        return true;
      },
    });
    if (take.streaming()) fail('The stream ended before its summary (connection lost?).');
  } catch (e) {
    if (take.state === 'stopped' || take.state === 'done' || e.name === 'AbortError') return;
    if (e instanceof HttpError) {
      fail(e.message);
    } else {
      fail(e instanceof SyntaxError ? `Bad line from the server: ${e.message}`
                                    : `Could not reach the server: ${e.message}`);
    }
  } finally {
    abort = null;
    setBusy(false);
  }
}

// A live take: the capture starts, then the socket; PCM goes up as it is captured.
async function startLive() {
  const source = ui.source.value === 'microphone' ? 'microphone' : file;
  if (!source) return;
  const options = readFormOptions();
  if (!options) return;
  startTake(true);
  ui.audio.removeAttribute('src');
  ui.audio.load();
  setBusy(true);
  setStatus(source === 'microphone' ? 'Asking for the microphone…' : 'Starting the music…');
  const session = { musicEnded: false, capture: null, socket: null, clock: null, pending: [] };
  live = session;
  try {
    session.capture = await PcmCapture.start({
      source,
      delayPlayback: source !== 'microphone' && ui.delayPlayback.checked,
      onPcm: (pcm) => {
        if (session.musicEnded) return;
        if (session.socket && session.socket.open()) {
          session.socket.send(pcm);
        } else {
          session.pending.push(pcm);  // captured before the socket opened
        }
      },
      onEnded: () => {
        session.musicEnded = true;
        if (session.socket) session.socket.end();
        setStatus('The music ended: the last frames are coming…');
      },
    });
  } catch (e) {
    live = null;
    setBusy(false);
    fail(`The ${source === 'microphone' ? 'microphone' : 'music'} could not start: ${e.message}`);
    return;
  }
  if (take.state !== 'connecting') {  // stopped while the capture started
    session.capture.stop();
    return;
  }
  session.clock = new LiveClock(session.capture);
  options.pcm = {
    sampleRateHz: session.capture.sampleRate, channels: 1, encoding: 'PCM_ENCODING_S16LE',
  };
  session.socket = new LiveSocket({
    options,
    token: token(),
    onOpen: () => {
      for (const pcm of session.pending.splice(0)) session.socket.send(pcm);
      if (session.musicEnded) session.socket.end();
      setStatus(source === 'microphone' ? 'Listening: the dancer follows the microphone…'
                                        : 'Streaming the music as it plays…');
    },
    onMessage: (message) => onMessage(message),
    onClose: (code, reason) => onLiveClosed(session, code, reason),
  });
}

function onLiveClosed(session, code, reason) {
  if (live !== session) return;
  if (take.streaming()) {
    fail(code === 1000 ? 'The live stream ended before its summary.'
                       : `The live socket closed (code ${code}${reason ? ` ${reason}` : ''}).`);
  }
  endLive();
}

// After a live take: the capture and the socket end; the dancer keeps the last frame it drew (its
// clock stops with the capture). After the summary a file heard delayed plays out its delay.
function endLive({ afterSummary = false } = {}) {
  if (!live) return;
  const { capture, socket, clock: liveClock } = live;
  if (socket) socket.close();
  if (capture) {
    const tail = afterSummary && liveClock && ui.source.value === 'file-live' ? liveClock.delay || 0 : 0;
    setTimeout(() => capture.stop(), tail * 1000);
  }
  setBusy(false);
}

// One GenerateResponse from either transport.
function onMessage(message) {
  if (take.state === 'error' || take.state === 'stopped') return;
  let kind;
  try {
    kind = take.handle(message, live ? live.capture.musicTime() : 0);
  } catch (e) {
    fail(e instanceof StreamError ? describeError(e.code, e.message) : e.message);
    return;
  }
  if (kind === 'header') {
    const skeleton = take.header.skeleton;
    stage.buildFigure(skeleton.parents, take.header.jointNames || skeleton.jointNames || []);
  } else if (kind === 'first-motion') {
    const count = take.framesReceived;
    stage.standOnFloor(take.frames, count);
    playback.playRequestedAtFrames = count;
    if (live) {
      // The dancer runs behind the music by the first chunk's delay and a margin; a file heard
      // through the same delay agrees with it.
      live.clock.delay = take.delays[0] + LIVE_DELAY_MARGIN_SECONDS;
      live.capture.setPlaybackDelay(live.clock.delay);
      setStatus('Dancing to the music as it plays…');
    } else {
      fileClock.play();  // the dance starts now, with the music from frame 0
      setStatus('Dancing while the rest is generated…');
    }
    if (window.matchMedia('(max-width: 900px)').matches) {
      ui.viewport.scrollIntoView({ behavior: 'smooth', block: 'start' });
    }
  } else if (kind === 'summary') {
    drawBeats();
    showSummary(take.summary);
    setDownloads(take.framesReceived > 0);
    if (live) endLive({ afterSummary: true });
    if (!playback.stalled) setStatus(statusAfterTake());
  }
  updateProgress();
}

function statusAfterTake() {
  if (take.state === 'done') {
    const replay = take.live ? '' : ' Replay with the player below.';
    return `Done: ${take.summaryFrames} frames (${(take.summaryFrames / FPS).toFixed(1)} s).${replay}`;
  }
  if (take.state === 'stopped') return `Stopped after ${take.framesReceived} frames.`;
  return '';
}

function stop() {
  if (!take.streaming()) return;
  take.state = 'stopped';
  if (abort) abort.abort();
  if (live) endLive();  // closing the socket ends the call: the server frees its slot at once
  setDownloads(take.framesReceived > 0);
  setStatus(statusAfterTake());
}

function fail(message) {
  take.state = 'error';
  take.error = message;
  if (abort) abort.abort();
  if (live) endLive();
  showError(message);
  setStatus(take.framesReceived > 0 ? `Stopped by an error after ${take.framesReceived} frames.`
                                    : 'No dance: see the error.');
  setDownloads(take.exportable());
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
  const rows = [
    row('Frames', `${summary.frames} (${(Number(summary.frames) / FPS).toFixed(1)} s at 60 fps)`),
    row('Codes', `${summary.codes || 0} per body half`),
    row('Tempo', summary.bpm ? `${Number(summary.bpm).toFixed(1)} BPM, ${take.beats.length} beats` : `${take.beats.length} beats`),
    row('Features', s(t.featurizeSeconds)),
    row('First frame after', s(t.timeToFirstFrameSeconds)),
    row('Generation', s(t.generationSeconds)),
    row('Total', s(t.totalSeconds)),
    row('Queue wait', s(t.queueWaitSeconds)),
    row('Model steps', `${t.steps || 0}, mean batch ${Number(t.meanBatchSize || 0).toFixed(2)}`),
  ];
  const delay = take.delayStats();
  if (delay) {
    rows.push(row('Live delay', `median ${delay.median.toFixed(2)} s, max ${delay.max.toFixed(2)} s`));
  }
  ui.timings.replaceChildren(...rows);
}

function setDownloads(enabled) {
  for (const button of [ui.glb, ui.bvh, ui.npy]) button.disabled = !enabled;
}

function baseName() {
  if (take.live && ui.source.value === 'microphone') return 'microphone-bailando';
  const name = file ? file.name.replace(/\.[^.]+$/, '') : 'dance';
  return `${name || 'dance'}-bailando`;
}

async function exportDance(format, button) {
  const label = button.textContent;
  button.disabled = true;
  button.textContent = 'Exporting…';
  hideError();
  try {
    await saveExport(format, take, token(), baseName());
  } catch (e) {
    showError(`Export to .${format}: ${e.message}`);
  } finally {
    button.textContent = label;
    button.disabled = take.streaming() || take.framesReceived === 0;
  }
}

ui.glb.addEventListener('click', () => exportDance('glb', ui.glb));
ui.bvh.addEventListener('click', () => exportDance('bvh', ui.bvh));
ui.npy.addEventListener('click', () => saveNpy(take, baseName()));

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

function ready() {
  return ui.source.value === 'microphone' || file !== null;
}

function setBusy(busy) {
  ui.generate.disabled = busy || !ready();
  ui.stop.disabled = !busy;
  ui.file.disabled = busy;
  ui.source.disabled = busy;
}

// The button and the hints follow the source.
function showSource() {
  const isLive = liveSource();
  ui.generate.textContent = isLive ? 'Start live' : 'Generate and play';
  ui.delayPlaybackRow.hidden = ui.source.value !== 'file-live';
  ui.dropZone.hidden = ui.source.value === 'microphone';
  if (!take.streaming()) ui.generate.disabled = !ready();
  if (!take.streaming() && take.state === 'idle') {
    setStatus(ready() ? `Press “${ui.generate.textContent}”.` : 'Choose a music file to start.');
  }
}

function chooseFile(chosen) {
  if (!chosen) return;
  if (take.streaming()) return;
  file = chosen;
  const kb = (chosen.size / 1024).toFixed(0);
  ui.fileName.textContent = `${kb} KB, ready`;
  ui.generate.disabled = false;
  setStatus(`Press “${ui.generate.textContent}”.`);
}

ui.source.addEventListener('change', showSource);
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
  if (!dropped || take.streaming()) return;
  ui.file.files = event.dataTransfer.files;  // the input shows the dropped file's name
  chooseFile(dropped);
});

async function loadModelInfo() {
  try {
    const response = await fetch('v1/model', { headers: authHeaders(token()) });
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
  if (!stage.hasFigure() && skeleton && skeleton.parents && skeleton.restOffsets &&
      skeleton.parents.length === JOINTS && skeleton.restOffsets.length === FLOATS_PER_FRAME) {
    stage.buildFigure(skeleton.parents, skeleton.jointNames || []);
    const pose = stage.restPose(skeleton);
    stage.showPose(pose);
    stage.standOnFloor(pose, 1);
  }
}

showSource();
loadModelInfo();

// Read-only state for tests and the curious (tests/web).
window.bailandoViewer = Object.freeze({
  get state() { return take.state; },
  get error() { return take.error; },
  get live() { return take.live; },
  get framesReceived() { return take.framesReceived; },
  get expectedFrames() { return take.expectedFrames; },
  get summaryFrames() { return take.summaryFrames; },
  get currentFrame() { return playback.currentFrame; },
  get renderedTime() { return playback.renderedTime; },
  get renderedFrames() { return playback.renderedFrames; },
  get dancerInView() { return stage.pelvisInView(); },
  get audioTime() { return clock().time(); },
  get playing() { return clock().playing(); },
  get playRequestedAtFrames() { return playback.playRequestedAtFrames; },
  get beats() { return take.beats.length; },
  get beatTimes() { return [...take.beats]; },
  get beatFlashes() { return playback.beatFlashes; },
  get stalls() { return playback.stalls; },
  // Live takes: the measured delay ({latest, median, max} seconds), how far the dancer runs
  // behind the music, and the music time captured so far.
  get liveDelay() { return take.delayStats(); },
  get playbackDelay() { return live && live.clock ? live.clock.delay : null; },
  get musicTime() { return live && live.capture ? live.capture.musicTime() : 0; },
  get heardDelay() { return live && live.capture ? live.capture.heardDelay() : 0; },
  // The effective options the stream's header reports.
  get header() {
    const h = take.header || {};
    return {
      shift: h.shift || 0, latencyMode: h.latencyMode || 'LATENCY_MODE_UNSPECIFIED',
      startCodeUp: h.startCodeUp || '0', startCodeDown: h.startCodeDown || '0',
      temperature: h.temperature || 0, topK: h.topK || 0, topP: h.topP || 0, seed: h.seed || '0',
      live: Boolean(h.live), featureDelaySeconds: h.featureDelaySeconds || 0,
      cleanup: h.cleanup || 'MOTION_CLEANUP_UNSPECIFIED',
    };
  },
  get codes() { return take.codesUp.length; },
  renderedPose() { return stage.shownPoseArray(); },
});
