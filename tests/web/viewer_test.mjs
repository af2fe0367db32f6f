// The web viewer in a real browser: starts bailando-server (HTTP gateway on a free port) on the
// tiny fixture model, opens the page in Debian's Chromium (puppeteer-core, headless), uploads
// tests/data/audio/synth120.flac and checks: the dance starts at the first chunk, every frame
// arrives (frames received = the summary's), the canvas is not blank, the pose and the picture
// change while it plays, the .glb/.bvh/.npy downloads are well-formed, an API error is shown,
// Tab reaches every control; the same on a phone-sized viewport. Screenshots go to --out.
// Missing chromium, node_modules or the server binary is a failure, never a skip.
//
//   node tests/web/viewer_test.mjs --server build/bin/bailando-server --out DIR
//        [--python /usr/bin/python3] [--model DIR (default: convert tests/data/bailando-tiny)]
//        [--url http://host:port/ (a running server instead)] [--chromium /usr/bin/chromium]
// Run from the repository root.
import path from 'node:path';

import { createHarness, hook, parseArgs, poseChange, sleep } from './harness.mjs';

const h = createHarness('web_viewer_test', parseArgs(process.argv.slice(2)));
const { check, log, outDir } = h;
const audioPath = path.resolve('tests/data/audio/synth120.flac');

async function generate(page) {
  const input = await page.$('#audio-file');
  await input.uploadFile(audioPath);
  await page.waitForFunction(() => !document.getElementById('generate').disabled);
  await page.click('#generate');
  await page.waitForFunction(
    () => ['done', 'error', 'stopped'].includes(window.bailandoViewer.state),
    { timeout: 180000, polling: 100 });
  return hook(page);
}

// The canvas as Chromium composited it (an element screenshot, decoded by the page's own 2D
// canvas: no PNG decoder here): its distinct colours and a 96 x 64 RGB thumbnail to compare.
async function canvasPixels(page) {
  const canvas = await page.$('#scene');
  const png = await canvas.screenshot({ encoding: 'base64' });
  return page.evaluate(async (data) => {
    const image = new Image();
    image.src = `data:image/png;base64,${data}`;
    await image.decode();
    const c = document.createElement('canvas');
    c.width = image.width;
    c.height = image.height;
    const g = c.getContext('2d', { willReadFrequently: true });
    g.drawImage(image, 0, 0);
    const pixels = g.getImageData(0, 0, c.width, c.height).data;
    const colours = new Set();
    for (let i = 0; i < pixels.length; i += 4) {
      colours.add((pixels[i] << 16) | (pixels[i + 1] << 8) | pixels[i + 2]);
    }
    const thumb = document.createElement('canvas');
    thumb.width = 96;
    thumb.height = 64;
    const t = thumb.getContext('2d', { willReadFrequently: true });
    t.drawImage(image, 0, 0, 96, 64);
    const small = t.getImageData(0, 0, 96, 64).data;
    const rgb = [];
    for (let i = 0; i < small.length; i += 4) rgb.push(small[i], small[i + 1], small[i + 2]);
    return { width: c.width, height: c.height, colours: colours.size, rgb };
  }, png);
}

// Thumbnail cells whose colour differs noticeably.
function changedCells(a, b) {
  let changed = 0;
  for (let i = 0; i < a.rgb.length; i += 3) {
    const d = Math.abs(a.rgb[i] - b.rgb[i]) + Math.abs(a.rgb[i + 1] - b.rgb[i + 1]) +
              Math.abs(a.rgb[i + 2] - b.rgb[i + 2]);
    if (d > 24) changed += 1;
  }
  return changed;
}

// ---- Downloads ------------------------------------------------------------------------------

// ---- The test -------------------------------------------------------------------------------

async function desktop(base, summaryOut) {
  const { page, problems } = await h.openPage(base, { width: 1366, height: 900 });
  const downloads = path.join(outDir, 'downloads');
  await h.allowDownloads(downloads);

  // Tab from the top reaches every control, in a sensible order.
  const order = [];
  for (let i = 0; i < 30; ++i) {
    await page.keyboard.press('Tab');
    order.push(await page.evaluate(() => document.activeElement.id || document.activeElement.tagName));
  }
  const wanted = ['source', 'audio-file', 'latency-mode', 'cleanup', 'shift', 'start-code-up', 'start-code-down',
                  'temperature', 'top-k', 'top-p', 'seed', 'scene', 'follow'];
  const missing = wanted.filter((id) => !order.includes(id));
  check(missing.length === 0, `Tab reaches ${wanted.join(', ')}` +
        (missing.length ? `; not reached: ${missing.join(', ')} (order: ${order.join(' ')})` : ''));

  // An unset top-p is shown empty (its placeholder, 1, is the server's default), not as 0, and
  // nothing is sent: the stream's header reports the default.
  const topP = await page.$eval('#top-p', (e) => ({ value: e.value, placeholder: e.placeholder }));
  check(topP.value === '' && topP.placeholder === '1',
        `the unset Top-p field is empty with placeholder 1 (${JSON.stringify(topP)})`);

  const t0 = Date.now();
  const result = await generate(page);
  const defaultTopP = await page.evaluate(() => window.bailandoViewer.header.topP);
  check(defaultTopP === 1, `an unset Top-p sends nothing: the header's top_p is ${defaultTopP}`);
  log(`stream: state ${result.state}, ${result.framesReceived} frames received, expected ` +
      `${result.expectedFrames}, summary ${result.summaryFrames}, ${result.codes} codes, ` +
      `${result.beats} beats, playback asked for at ${result.playRequestedAtFrames} frames, ` +
      `${((Date.now() - t0) / 1000).toFixed(2)} s`);
  if (!check(result.state === 'done', `the stream ends with its summary (error: ${result.error})`)) {
    return page;
  }
  check(result.summaryFrames > 0 && result.framesReceived === result.summaryFrames,
        `frames received (${result.framesReceived}) = the summary's frames (${result.summaryFrames})`);
  check(result.expectedFrames === result.summaryFrames,
        `the header's expected frames (${result.expectedFrames}) = the summary's`);
  check(result.playRequestedAtFrames > 0 && result.playRequestedAtFrames < result.summaryFrames,
        `playback started at the first chunk (${result.playRequestedAtFrames} of ` +
        `${result.summaryFrames} frames there)`);
  check(result.beats > 0, `the summary's beats are on the timeline (${result.beats})`);
  summaryOut.frames = result.summaryFrames;

  // The music plays (from frame 0) and the skeleton follows it.
  await page.evaluate(() => {
    const audio = document.getElementById('audio');
    audio.currentTime = 0;
    return audio.play();
  });
  await page.waitForFunction(() => window.bailandoViewer.currentFrame >= 60, { timeout: 20000 })
    .catch(() => {});
  // (A software renderer on a busy machine may draw only a few frames a second: wait for ticks,
  // not for a fixed time.)
  const a = await hook(page);
  const ticksA = await page.evaluate(() => window.bailandoViewer.renderedFrames);
  const startA = Date.now();
  await page.waitForFunction(
    (frame, ticks) => window.bailandoViewer.currentFrame > frame + 10 &&
                      window.bailandoViewer.renderedFrames >= ticks + 3,
    { timeout: 30000, polling: 50 }, a.currentFrame, ticksA).catch(() => {});
  const b = await hook(page);
  const ticksB = await page.evaluate(() => window.bailandoViewer.renderedFrames);
  log(`the page drew ${ticksB - ticksA} frames in ${((Date.now() - startA) / 1000).toFixed(2)} s`);
  check(b.currentFrame > a.currentFrame && a.currentFrame >= 60,
        `playing with the music: frame ${a.currentFrame} at ${a.audioTime.toFixed(2)} s, then ` +
        `${b.currentFrame} at ${b.audioTime.toFixed(2)} s`);
  check(b.currentFrame === Math.min(Math.floor(b.renderedTime * 60), b.framesReceived - 1),
        `the frame drawn = floor(audio time x 60) (${b.currentFrame} at ` +
        `${b.renderedTime.toFixed(3)} s)`);
  const change = poseChange(a.pose, b.pose);
  check(change > 0.01, `the pose changes between frames ${a.currentFrame} and ${b.currentFrame} ` +
        `(a joint moves ${change.toFixed(3)} m relative to the pelvis)`);

  // Two stills (paused at 1 s and at the middle): the canvas is not blank, and the picture
  // changes with the pose. (A screenshot takes long in a software renderer: pausing keeps the
  // frame put.)
  const still = async (seconds) => {
    await page.evaluate((t) => {
      const audio = document.getElementById('audio');
      audio.pause();
      audio.currentTime = t;
    }, seconds);
    // A tick after the seek drew the frame of the audio's time.
    await page.waitForFunction(() => {
      const audio = document.getElementById('audio');
      const v = window.bailandoViewer;
      return !audio.seeking && v.renderedTime === audio.currentTime &&
             v.currentFrame === Math.min(Math.floor(audio.currentTime * 60), v.framesReceived - 1);
    }, { timeout: 30000, polling: 50 });
    await sleep(800);  // the camera's follow easing settles
    const h = await hook(page);
    return { pose: h.pose, pixels: await canvasPixels(page), frame: h.currentFrame, inView: h.inView };
  };
  const first = await still(1);
  const second = await still(result.summaryFrames / 120 + 0.3);
  check(first.pixels.colours > 1 && second.pixels.colours > 1,
        `the canvas is not blank (${first.pixels.width}x${first.pixels.height}, ` +
        `${first.pixels.colours} and ${second.pixels.colours} colours)`);
  check(first.inView && second.inView,
        `the dancer is in the camera's view at frames ${first.frame} and ${second.frame}`);
  const stillChange = poseChange(first.pose, second.pose);
  const changed = changedCells(first.pixels, second.pixels);
  check(stillChange > 0.01 && changed >= 10,
        `frames ${first.frame} and ${second.frame} differ: a joint moves ` +
        `${stillChange.toFixed(3)} m, ${changed} of 96 x 64 thumbnail cells change`);

  const shot = path.join(outDir, 'web-viewer.png');
  await page.evaluate(() => window.scrollTo(0, 0));  // Tab scrolled the page
  await sleep(300);
  await page.screenshot({ path: shot });
  log(`screenshot: ${shot}`);

  // Downloads, while paused at frame 0 so the .npy's first frame can be compared.
  await page.evaluate(() => {
    const audio = document.getElementById('audio');
    audio.pause();
    audio.currentTime = 0;
  });
  await page.waitForFunction(() => window.bailandoViewer.currentFrame === 0, { timeout: 5000 });
  await sleep(100);
  const firstPose = (await hook(page)).pose;
  const glb = await h.download(page, '#download-glb', downloads, '.glb');
  if (glb) h.checkGlb(glb);
  const bvh = await h.download(page, '#download-bvh', downloads, '.bvh');
  if (bvh) h.checkBvh(bvh, result.summaryFrames);
  const npy = await h.download(page, '#download-npy', downloads, '.npy');
  if (npy) h.checkNpy(npy, result.summaryFrames, firstPose);

  check(problems.length === 0, `no page errors${problems.length ? `: ${problems.join('; ')}` : ''}`);

  // An API error reaches the person: a shift outside the model's window. (Chromium logs the
  // 400 on the console: expected here.)
  await page.$eval('#shift', (e) => { e.value = '100000'; });
  await page.click('#generate');
  await page.waitForFunction(() => window.bailandoViewer.state === 'error', { timeout: 30000 })
    .catch(() => {});
  const shown = await page.$eval('#error', (e) => (e.hidden ? '' : e.textContent));
  check(/INVALID_ARGUMENT/.test(shown), `an invalid shift shows the API's error: "${shown}"`);
  await page.$eval('#shift', (e) => { e.value = '0'; });

  // Stop in the middle of a (throttled) stream: the page keeps what arrived and offers it.
  const cdp = await page.createCDPSession();
  await cdp.send('Network.enable');
  await cdp.send('Network.emulateNetworkConditions',
                 { offline: false, latency: 0, downloadThroughput: 20000, uploadThroughput: -1 });
  await page.click('#generate');
  await page.waitForFunction(() => window.bailandoViewer.framesReceived >= 16, { timeout: 60000 });
  await page.focus('#stop');  // the keyboard way
  await page.keyboard.press('Enter');
  await page.waitForFunction(() => window.bailandoViewer.state !== 'streaming', { timeout: 10000 })
    .catch(() => {});
  const stopped = await hook(page);
  await cdp.send('Network.emulateNetworkConditions',
                 { offline: false, latency: 0, downloadThroughput: -1, uploadThroughput: -1 });
  const npyEnabled = await page.$eval('#download-npy', (e) => !e.disabled);
  check(stopped.state === 'stopped' && stopped.framesReceived > 0 &&
        stopped.framesReceived < result.summaryFrames && npyEnabled,
        `Stop (keyboard) mid-stream: state ${stopped.state} after ${stopped.framesReceived} ` +
        `frames, downloads ${npyEnabled ? 'offered' : 'not offered'}`);
  return page;
}

// A phone: options set in the form (the cleanup too) reach the server (the header's effective
// options), and a stream slower than the music (throttled network) pauses the music until frames
// arrive.
async function phone(base) {
  const { page, problems } = await h.openPage(base, {
    width: 390, height: 844, deviceScaleFactor: 2, isMobile: true, hasTouch: true,
  });
  await page.select('#latency-mode', 'LATENCY_MODE_LOW');
  await page.select('#cleanup', 'MOTION_CLEANUP_RIGID');
  const fill = async (selector, value) => {
    await page.$eval(selector, (e) => { e.value = ''; });
    await page.type(selector, value);
  };
  await fill('#shift', '4');
  await fill('#start-code-up', '3');
  await fill('#start-code-down', '5');
  await fill('#temperature', '0.8');
  await fill('#top-k', '10');
  await fill('#top-p', '0.9');
  await fill('#seed', '7');
  // About 20 KB/s: the stream (~0.7 KB a frame) arrives at about half the music's speed.
  const cdp = await page.createCDPSession();
  await cdp.send('Network.enable');
  await cdp.send('Network.emulateNetworkConditions',
                 { offline: false, latency: 0, downloadThroughput: 20000, uploadThroughput: -1 });
  const t0 = Date.now();
  const result = await generate(page);
  await cdp.send('Network.emulateNetworkConditions',
                 { offline: false, latency: 0, downloadThroughput: -1, uploadThroughput: -1 });
  const seconds = (Date.now() - t0) / 1000;
  check(result.state === 'done' && result.framesReceived === result.summaryFrames,
        `phone viewport: ${result.framesReceived} of ${result.summaryFrames} frames ` +
        `(${result.state}${result.error ? `: ${result.error}` : ''}) in ${seconds.toFixed(1)} s`);
  const header = await page.evaluate(() => window.bailandoViewer.header);
  const want = { shift: 4, latencyMode: 'LATENCY_MODE_LOW', startCodeUp: '3', startCodeDown: '5',
                 temperature: 0.8, topK: 10, topP: 0.9, seed: '7', cleanup: 'MOTION_CLEANUP_RIGID' };
  const wrong = Object.keys(want).filter((k) => (typeof want[k] === 'number'
    ? Math.abs(Number(header[k]) - want[k]) > 1e-6 : String(header[k]) !== want[k]));
  check(wrong.length === 0, `the form's options reach the server: header ${JSON.stringify(header)}`);
  const stalls = await page.evaluate(() => window.bailandoViewer.stalls);
  check(stalls > 0 && seconds > result.summaryFrames / 60,
        `a stream slower than the music (${seconds.toFixed(1)} s for ` +
        `${(result.summaryFrames / 60).toFixed(1)} s of dance) paused the music ${stalls} time(s)`);
  await page.waitForFunction(() => {
    const audio = document.getElementById('audio');
    return !audio.paused || audio.ended;
  }, { timeout: 10000 }).catch(() => {});
  const audioState = await page.evaluate(() => {
    const audio = document.getElementById('audio');
    return { paused: audio.paused, ended: audio.ended, time: audio.currentTime };
  });
  check(!audioState.paused || audioState.ended,
        `the music resumed once frames arrived (${JSON.stringify(audioState)})`);
  const overflow = await page.evaluate(() => document.documentElement.scrollWidth - window.innerWidth);
  check(overflow <= 0, `phone viewport: no horizontal scrolling (overflow ${overflow} px)`);
  await page.evaluate(() => window.scrollTo(0, 0));
  await sleep(300);
  const shot = path.join(outDir, 'web-viewer-phone.png');
  await page.screenshot({ path: shot, fullPage: true });
  log(`screenshot: ${shot}`);
  check(problems.length === 0, `phone: no page errors${problems.length ? `: ${problems.join('; ')}` : ''}`);
}

async function main() {
  let base = h.args.url;
  if (!base) {
    const modelDir = h.args.model ? path.resolve(h.args.model) : h.convertTinyModel();
    log(`model: ${modelDir}`);
    const server = await h.startServer(path.resolve(h.args.server || 'build/bin/bailando-server'),
                                       modelDir);
    base = server.base;
  }
  const info = await (await fetch(new URL('v1/model', base))).json();
  log(`page: ${base} (model ${info.name})`);
  await h.launch();
  const summary = {};
  await desktop(base, summary);
  await phone(base);
  await h.finish();
}

main().catch((e) => h.fatal(e.stack || String(e)));
