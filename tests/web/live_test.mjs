// The page's Live source in Debian's Chromium, on a one-slot, token-protected server (models/demo):
//   - the microphone (Chromium's fake device playing a test clip as WAV): the first frames come
//     within the live delay target, the measured delay is shown, the pose changes, the beat flash
//     fires; a second stream is refused while the page holds the slot, and Stop frees it (the next
//     stream is admitted at once); the .npy download after the take has its frames;
//   - no token: the socket is refused and the page says UNAUTHENTICATED;
//   - a file played live, heard through the stream's delay: the whole file arrives (its frames
//     cover its duration), its beats are the music's (120 BPM), the dancer shows the frame of the
//     music being heard, and the downloads work.
// The screenshot of the live take goes to --out (web-viewer-live.png, the README's).
//
//   node tests/web/live_test.mjs --server build/bin/bailando-server --out DIR
//        [--model DIR (default: models/demo)] [--chromium /usr/bin/chromium]
// Run from the repository root.
import fs from 'node:fs';
import path from 'node:path';
import WebSocket from 'ws';

import { createHarness, hook, parseArgs, poseChange, sleep } from './harness.mjs';

const h = createHarness('web_live_test', parseArgs(process.argv.slice(2)));
const { check, log, outDir } = h;

const TOKEN = 'web-live-test-token-0123456789';
// A live frame's delay the page must stay under in low-latency mode (docs/service.md measures
// 0.23 s p50 / 0.29 s p95 per frame on the demo model; the software-rendered page shares the
// 2 cores with the server here).
const DELAY_TARGET_SECONDS = 1.0;
const MIC_CLIP = 'tests/data/audio/media_threat_80s_8s.flac';
const FILE_CLIP = 'tests/data/audio/synth120.flac';  // 120 BPM: a beat every 0.5 s

const state = (page) => page.evaluate(() => {
  const v = window.bailandoViewer;
  return { state: v.state, error: v.error, framesReceived: v.framesReceived,
           liveDelay: v.liveDelay, playbackDelay: v.playbackDelay, musicTime: v.musicTime,
           beatFlashes: v.beatFlashes, beats: v.beats, summaryFrames: v.summaryFrames,
           currentFrame: v.currentFrame, renderedTime: v.renderedTime, header: v.header };
});

// A socket from outside the page (npm ws): admitted (its header comes) or refused (its error).
async function probeSlot(base, token) {
  const url = `${base.replace(/^http/, 'ws')}v1/live`;
  const ws = new WebSocket(url, ['bailando.v1',
    `bailando.bearer.${Buffer.from(token).toString('base64url')}`]);
  const answer = await new Promise((resolve) => {
    ws.on('open', () => ws.send(JSON.stringify(
      { pcm: { sampleRateHz: 16000, channels: 1, encoding: 'PCM_ENCODING_S16LE' } })));
    ws.on('message', (data) => resolve(JSON.parse(data.toString())));
    ws.on('error', (e) => resolve({ error: { code: 'SOCKET', message: e.message } }));
    setTimeout(() => resolve({ error: { code: 'TIMEOUT', message: 'no answer in 10 s' } }), 10000);
  });
  ws.close();
  return answer;
}

async function setToken(page, value) {
  await page.$eval('#token', (e, v) => {
    e.value = v;
    e.dispatchEvent(new Event('change'));
  }, value);
}

async function microphone(page, base) {
  await page.select('#source', 'microphone');
  await page.select('#latency-mode', 'LATENCY_MODE_LOW');
  const t0 = Date.now();
  await page.click('#generate');
  await page.waitForFunction(() => window.bailandoViewer.framesReceived > 0 ||
                                   window.bailandoViewer.state === 'error',
                             { timeout: 30000, polling: 50 });
  const first = await state(page);
  const firstSeconds = (Date.now() - t0) / 1000;
  if (!check(first.state === 'streaming' && first.header.live,
             `microphone: the live stream runs (${first.state}${first.error ? `: ${first.error}` : ''})`)) {
    return;
  }
  check(first.liveDelay && first.liveDelay.latest < DELAY_TARGET_SECONDS,
        `microphone: the first frames came ${firstSeconds.toFixed(2)} s after Start, their delay ` +
        `${first.liveDelay?.latest.toFixed(3)} s (target ${DELAY_TARGET_SECONDS} s; front end ` +
        `${first.header.featureDelaySeconds.toFixed(3)} s)`);

  // Ten seconds of music: past the beat tracker's first 4 s, and enough chunks for the delay.
  const a = await hook(page);
  await page.waitForFunction(() => window.bailandoViewer.musicTime > 10, { timeout: 40000, polling: 100 });
  const b = await hook(page);
  const later = await state(page);
  log(`microphone: ${later.framesReceived} frames in ${later.musicTime.toFixed(1)} s of music, ` +
      `delay ${JSON.stringify(later.liveDelay)}, the dancer ${later.playbackDelay?.toFixed(2)} s ` +
      `behind, ${later.beats} beats, ${later.beatFlashes} flashes`);
  check(later.liveDelay.median < DELAY_TARGET_SECONDS && later.liveDelay.max < 2 * DELAY_TARGET_SECONDS,
        `microphone: the measured delay stays low (median ${later.liveDelay.median.toFixed(3)} s, ` +
        `max ${later.liveDelay.max.toFixed(3)} s)`);
  check(Math.abs(later.framesReceived / 60 - later.musicTime) < 1.5 * DELAY_TARGET_SECONDS,
        `microphone: the frames keep up with the music (${(later.framesReceived / 60).toFixed(2)} s ` +
        `of dance for ${later.musicTime.toFixed(2)} s of music)`);
  const change = poseChange(a.pose, b.pose);
  check(change > 0.01, `microphone: the pose changes (frames ${a.currentFrame} and ` +
        `${b.currentFrame}: a joint moves ${change.toFixed(3)} m)`);
  check(later.beats > 0 && later.beatFlashes > 0,
        `microphone: the beat flash fires (${later.beatFlashes} flashes, ${later.beats} beats committed)`);
  const shown = await page.$eval('#live-delay', (e) => (e.hidden ? '' : e.textContent));
  check(/Live delay \d\.\d\d s/.test(shown), `microphone: the page shows the delay: "${shown}"`);

  await page.evaluate(() => window.scrollTo(0, 0));
  const shot = path.join(outDir, 'web-viewer-live.png');
  await page.screenshot({ path: shot });
  log(`screenshot: ${shot}`);

  // The page holds the only slot; Stop frees it at once.
  const busy = await probeSlot(base, TOKEN);
  check(busy.error && busy.error.code === 'RESOURCE_EXHAUSTED',
        `while the page streams, another stream is refused (${JSON.stringify(busy).slice(0, 120)})`);
  await page.click('#stop');
  await page.waitForFunction(() => window.bailandoViewer.state === 'stopped', { timeout: 5000 });
  const stoppedAt = Date.now();
  const next = await probeSlot(base, TOKEN);
  check(next.header && next.header.live,
        `after Stop the next stream is admitted at once (${Date.now() - stoppedAt} ms to its ` +
        `header${next.error ? `; got ${next.error.code}: ${next.error.message}` : ''})`);

  const stopped = await state(page);
  const downloads = path.join(outDir, 'downloads-microphone');
  await h.allowDownloads(downloads);
  const npy = await h.download(page, '#download-npy', downloads, '.npy');
  if (npy) h.checkNpy(npy, stopped.framesReceived, null);
}

async function withoutToken(page) {
  await setToken(page, '');
  await page.select('#source', 'microphone');
  await page.click('#generate');
  await page.waitForFunction(() => window.bailandoViewer.state === 'error', { timeout: 20000 })
    .catch(() => {});
  const shown = await page.$eval('#error', (e) => (e.hidden ? '' : e.textContent));
  const s = await state(page);
  check(s.state === 'error' && /UNAUTHENTICATED/.test(shown) && s.framesReceived === 0,
        `without the token the socket is refused: "${shown}"`);
  await setToken(page, TOKEN);
}

async function fileLive(page) {
  await page.select('#source', 'file-live');
  const delayed = await page.$eval('#delay-playback', (e) => e.checked);
  check(delayed, 'a file played live is heard through the stream\'s delay by default');
  const input = await page.$('#audio-file');
  await input.uploadFile(path.resolve(FILE_CLIP));
  await page.waitForFunction(() => !document.getElementById('generate').disabled);
  await page.click('#generate');
  await page.waitForFunction(() => window.bailandoViewer.playbackDelay !== null ||
                                   window.bailandoViewer.state === 'error',
                             { timeout: 30000, polling: 50 });
  // While it plays: the music is heard as late as the dancer runs behind it (the DelayNode's
  // delay = the dancer's), and each frame drawn is the one of its clock's time.
  const samples = [];
  for (let i = 0; i < 5; ++i) {
    await sleep(500);
    samples.push(await page.evaluate(() => {
      const v = window.bailandoViewer;
      return { frame: v.currentFrame, time: v.renderedTime, received: v.framesReceived,
               dancer: v.playbackDelay, heard: v.heardDelay };
    }));
  }
  const agree = samples.every((x) => Math.abs(x.heard - x.dancer) < 1e-3 &&
    x.frame === Math.max(0, Math.min(Math.floor(x.time * 60), x.received - 1)));
  check(agree && samples[0].dancer > 0,
        `file played live: heard ${samples[0].heard.toFixed(3)} s late, the dancer ` +
        `${samples[0].dancer.toFixed(3)} s behind, each frame drawn is its music's ` +
        `(${samples.map((x) => `${x.frame}@${x.time.toFixed(2)}s`).join(' ')})`);
  await page.waitForFunction(() => ['done', 'error', 'stopped'].includes(window.bailandoViewer.state),
                             { timeout: 60000, polling: 100 });
  const s = await state(page);
  const beats = await page.evaluate(() => window.bailandoViewer.beatTimes);
  // The tempo is judged from the second beat on: the first is where the tracker first hears an
  // onset, which depends on when the page's capture began within the file's first attack (0.05 s
  // and 0.10 s in runs here, the later ones at 0.53, 1.03, ...), not on the music's tempo.
  const steady = beats.slice(1);
  const intervals = steady.slice(1).map((t, i) => t - steady[i]);
  const offBeat = Math.max(...intervals.map((d) => Math.abs(d - 0.5)));
  log(`file played live: ${s.summaryFrames} frames, delay ${JSON.stringify(s.liveDelay)}, ` +
      `heard ${s.playbackDelay?.toFixed(2)} s late, beats ${beats.map((t) => t.toFixed(2)).join(' ')}`);
  if (!check(s.state === 'done', `file played live: the take ends with its summary (${s.state}` +
             `${s.error ? `: ${s.error}` : ''})`)) {
    return;
  }
  // From its first sound to the 'ended' event (which comes a little after the last sample).
  const seconds = s.summaryFrames / 60;
  check(seconds > 6.04 - 0.2 && seconds < 6.04 + 0.4,
        `file played live: the whole file arrived (${seconds.toFixed(2)} s of dance for the ` +
        '6.04 s file)');
  check(steady.length >= 3 && offBeat < 0.05,
        `file played live: its beats are the music's 120 BPM (${beats.length} beats, intervals ` +
        `from the second on within ${(offBeat * 1000).toFixed(0)} ms of 0.5 s)`);
  const downloads = path.join(outDir, 'downloads-file-live');
  await h.allowDownloads(downloads);
  const bvh = await h.download(page, '#download-bvh', downloads, '.bvh');
  if (bvh) h.checkBvh(bvh, s.summaryFrames);
  const npy = await h.download(page, '#download-npy', downloads, '.npy');
  if (npy) h.checkNpy(npy, s.summaryFrames, null);
}

async function main() {
  const tokens = path.join(outDir, 'tokens.txt');
  fs.writeFileSync(tokens, `${TOKEN}\n`);
  const server = await h.startServer(
    path.resolve(h.args.server || 'build/bin/bailando-server'),
    path.resolve(h.args.model || 'models/demo'),
    ['--max_active_streams=1', '--max_queued_streams=0', `--auth_tokens_file=${tokens}`]);
  const wav = h.convertAudio(MIC_CLIP, { rate: 48000 });
  await h.launch(['--use-fake-ui-for-media-stream', '--use-fake-device-for-media-stream',
                  `--use-file-for-fake-audio-capture=${wav}`]);
  const { page, problems } = await h.openPage(server.base, { width: 1366, height: 900 });
  await setToken(page, TOKEN);
  await microphone(page, server.base);
  await withoutToken(page);
  await fileLive(page);
  // The page asks for the model's info without a token first (and again when it is cleared):
  // those 401s are the server doing its job.
  const unexpected = problems.filter((p) => !/status of 401/.test(p));
  check(unexpected.length === 0,
        `no page errors but the expected 401s${unexpected.length ? `: ${unexpected.join('; ')}` : ''}`);
  await h.finish();
}

main().catch((e) => h.fatal(e.stack || String(e)));
