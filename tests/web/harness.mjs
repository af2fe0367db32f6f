// What the web tests share: arguments, checks and the failure report, the server under test
// (bailando-server with its HTTP gateway on a free port), the tiny fixture model, test audio as
// WAV or raw PCM (ffmpeg), and Debian's Chromium through puppeteer-core with the page's hook.
// Missing chromium, node_modules, ffmpeg or the server binary is a failure, never a skip.
import { spawn, spawnSync } from 'node:child_process';
import fs from 'node:fs';
import http from 'node:http';
import https from 'node:https';
import path from 'node:path';
import { setTimeout as sleep } from 'node:timers/promises';

export { sleep };

export function parseArgs(list) {
  const out = {};
  for (let i = 0; i < list.length; ++i) {
    const m = /^--([a-z_-]+)(?:=(.*))?$/.exec(list[i]);
    if (!m) throw new Error(`unexpected argument ${list[i]}`);
    out[m[1]] = m[2] !== undefined ? m[2] : list[++i];
  }
  return out;
}

// One test run: its name, output folder, checks, and what to shut down at the end.
export function createHarness(name, args) {
  const h = {
    name,
    args,
    outDir: path.resolve(args.out || `${name}.out`),
    python: args.python || '/usr/bin/python3',
    chromiumPath: args.chromium || '/usr/bin/chromium',
    failures: 0,
    pageProblems: [],  // of every page, for a failure's report
    servers: [],
    browser: null,
  };
  fs.mkdirSync(h.outDir, { recursive: true });

  h.log = (text) => console.log(`${name}: ${text}`);
  h.check = (ok, text) => {
    if (ok) {
      h.log(`ok: ${text}`);
    } else {
      h.failures += 1;
      console.error(`${name}: FAIL: ${text}`);
    }
    return ok;
  };
  h.cleanup = async () => {
    if (h.browser) await h.browser.close().catch(() => {});
    h.browser = null;
    for (const server of h.servers.splice(0)) await stopServer(server);
  };
  h.fatal = (text) => {
    console.error(`${name}: FAIL: ${text}`);
    if (h.pageProblems.length) console.error(`${name}: the pages reported: ${h.pageProblems.join('; ')}`);
    h.cleanup().finally(() => process.exit(1));
    throw new Error(text);  // stops the caller; the exit above ends the process
  };
  // The end of a run: exit 1 if a check failed.
  h.finish = async () => {
    await h.cleanup();
    if (h.failures > 0) {
      console.error(`${name}: ${h.failures} check(s) failed`);
      process.exit(1);
    }
    h.log('all checks passed');
  };

  // ---- The server ---------------------------------------------------------------------------

  // tests/data/bailando-tiny converted with the reference sampler's start codes (as
  // tests/model/test_models.cc does).
  h.convertTinyModel = () => {
    const dir = path.join(h.outDir, 'bailando-tiny');
    const data = 'tests/data/bailando-tiny';
    const result = spawnSync(h.python, [
      'tools/convert_bailando_checkpoint.py', '--vqvae', `${data}/vqvae.pt`, '--gpt',
      `${data}/gpt.pt`, '--config', `${data}/config.yaml`, '--start-codes', '19,25', '--out', dir,
    ], { encoding: 'utf8' });
    if (result.status !== 0) {
      h.fatal(`converting the tiny model failed (${h.python}):\n${result.stdout}\n${result.stderr}`);
    }
    return dir;
  };

  // Starts bailando-server on `modelDir` with its gateway on a free port (and `flags`); returns
  // the page's URL once the model answers.
  h.startServer = async (binary, modelDir, flags = [], { label = 'server', ca } = {}) => {
    if (!fs.existsSync(binary)) {
      h.fatal(`${binary} does not exist: build it (cmake --build <dir> --target bailando-server)`);
    }
    const logPath = path.join(h.outDir, `${label}.log`);
    const logFile = fs.openSync(logPath, 'w');
    const server = spawn(binary, [
      `--model_dir=${modelDir}`, '--listen=127.0.0.1:0', '--metrics_listen=',
      '--http_listen=127.0.0.1:0', ...flags,
    ], { stdio: ['ignore', logFile, logFile] });
    h.servers.push(server);
    const deadline = Date.now() + 120000;
    while (Date.now() < deadline) {
      const m = /HTTP gateway listening on port (\d+)/.exec(fs.readFileSync(logPath, 'utf8'));
      if (m) {
        h.log(`${label} log: ${logPath}`);
        server.base = `${ca ? 'https' : 'http'}://127.0.0.1:${m[1]}/`;
        await h.waitReady(server.base, ca);
        return server;
      }
      if (server.exitCode !== null) break;
      await sleep(100);
    }
    return h.fatal(`the ${label} did not log its HTTP port (exit ${server.exitCode}); its log:\n` +
                   fs.readFileSync(logPath, 'utf8'));
  };

  // Waits until GET /readyz answers 200 (the model is loaded); `ca` for an HTTPS gateway.
  h.waitReady = async (base, ca) => {
    const deadline = Date.now() + 120000;
    let last = '';
    while (Date.now() < deadline) {
      try {
        const status = await httpStatus(new URL('readyz', base), ca);
        if (status === 200) return;
        last = `HTTP ${status}`;
      } catch (e) {
        last = e.message;
      }
      await sleep(250);
    }
    h.fatal(`GET /readyz never answered 200 (${last})`);
  };

  // A test clip as WAV (for Chromium's fake microphone) or raw PCM, made by ffmpeg.
  h.convertAudio = (source, { rate, channels = 1, format = 'wav' }) => {
    const out = path.join(h.outDir, `${path.basename(source).replace(/\.[^.]+$/, '')}-${rate}.${format === 'wav' ? 'wav' : 's16'}`);
    const result = spawnSync('ffmpeg', [
      '-loglevel', 'error', '-y', '-i', source, '-ac', String(channels), '-ar', String(rate),
      ...(format === 'wav' ? ['-c:a', 'pcm_s16le'] : ['-f', 's16le']), out,
    ], { encoding: 'utf8' });
    if (result.status !== 0) h.fatal(`ffmpeg could not convert ${source}: ${result.stderr}`);
    return out;
  };

  // ---- Pages --------------------------------------------------------------------------------

  h.launch = async (extraArgs = []) => {
    if (!fs.existsSync(h.chromiumPath)) {
      h.fatal(`${h.chromiumPath} missing: install Debian's chromium (scripts/install-deps.sh does)`);
    }
    let puppeteer;
    try {
      puppeteer = (await import('puppeteer-core')).default;
    } catch (e) {
      h.fatal(`puppeteer-core missing: run 'npm ci' at the repository root (${e.message})`);
    }
    h.browser = await puppeteer.launch({
      executablePath: h.chromiumPath,
      headless: true,
      args: [
        '--no-sandbox', '--autoplay-policy=no-user-gesture-required',
        // WebGL without a GPU: ANGLE on SwiftShader.
        '--use-angle=swiftshader', '--enable-unsafe-swiftshader', '--ignore-gpu-blocklist',
        ...extraArgs,
      ],
    });
    h.log(`browser: ${await h.browser.version()}`);
    return h.browser;
  };

  h.openPage = async (base, viewport) => {
    const page = await h.browser.newPage();
    await page.setViewport(viewport);
    const problems = [];
    problems.push = (...items) => {
      h.pageProblems.push(...items);
      return Array.prototype.push.apply(problems, items);
    };
    page.on('pageerror', (e) => problems.push(`page error: ${e.message}`));
    page.on('console', (m) => {
      if (m.type() === 'error') problems.push(`console error: ${m.text()}`);
    });
    page.on('requestfailed', (r) => {
      // Aborted streams are the page's own doing (a stop or an error line).
      if (!r.url().includes('/v1/generate')) problems.push(`request failed: ${r.url()}`);
    });
    await page.goto(base, { waitUntil: 'load' });
    await page.waitForFunction(() => window.bailandoViewer !== undefined, { timeout: 20000 });
    return { page, problems };
  };

  // ---- Downloads ----------------------------------------------------------------------------

  // An empty folder the browser saves downloads into.
  h.allowDownloads = async (dir) => {
    fs.rmSync(dir, { recursive: true, force: true });
    fs.mkdirSync(dir, { recursive: true });
    const session = await h.browser.target().createCDPSession();
    await session.send('Browser.setDownloadBehavior', { behavior: 'allow', downloadPath: dir });
  };

  // Clicks `button` and waits for the new file ending in `suffix` in `dir`.
  h.download = async (page, button, dir, suffix) => {
    const before = new Set(fs.readdirSync(dir));
    await page.click(button);
    const deadline = Date.now() + 60000;
    while (Date.now() < deadline) {
      const done = fs.readdirSync(dir).filter(
        (f) => !before.has(f) && f.endsWith(suffix) && !f.endsWith('.crdownload'));
      if (done.length > 0) {
        await sleep(200);  // let Chromium finish the rename
        return path.join(dir, done[0]);
      }
      await sleep(100);
    }
    const shown = await page.$eval('#error', (e) => (e.hidden ? '' : e.textContent));
    h.check(false, `no ${suffix} download within 60 s${shown ? ` (page error: ${shown})` : ''}`);
    return null;
  };

  h.checkGlb = (file) => {
    const bytes = fs.readFileSync(file);
    h.check(bytes.length > 20 && bytes.toString('latin1', 0, 4) === 'glTF' &&
            bytes.readUInt32LE(4) === 2 && bytes.readUInt32LE(8) === bytes.length,
            `.glb download ${path.basename(file)}: glTF 2 magic, length field = ${bytes.length} bytes`);
  };

  h.checkBvh = (file, frames) => {
    const text = fs.readFileSync(file, 'utf8');
    const m = /\nFrames:\s*(\d+)/.exec(text);
    h.check(text.startsWith('HIERARCHY') && text.includes('\nMOTION') && m && Number(m[1]) === frames,
            `.bvh download ${path.basename(file)}: HIERARCHY, MOTION, Frames: ${m ? m[1] : '?'} ` +
            `(want ${frames}), ${text.length} bytes`);
  };

  h.checkNpy = (file, frames, firstPose) => {
    const bytes = fs.readFileSync(file);
    const magic = bytes.subarray(0, 8).equals(Buffer.from([0x93, 0x4e, 0x55, 0x4d, 0x50, 0x59, 1, 0]));
    const headerLength = bytes.readUInt16LE(8);
    const header = bytes.toString('latin1', 10, 10 + headerLength);
    const want = `'shape': (${frames}, 24, 3)`;
    h.check(magic && (10 + headerLength) % 64 === 0 && header.endsWith('\n') &&
            header.includes("'descr': '<f4'") && header.includes("'fortran_order': False") &&
            header.includes(want) && bytes.length === 10 + headerLength + frames * 72 * 4,
            `.npy download ${path.basename(file)}: v1 header ${JSON.stringify(header.trim())}, ` +
            `${bytes.length} bytes`);
    // numpy itself reads it back, and frame 0 is what the page drew at frame 0.
    const script = 'import sys, numpy as np\n' +
                   'a = np.load(sys.argv[1])\n' +
                   'print(a.shape, a.dtype, " ".join("%.6g" % v for v in a[0].ravel()))';
    const result = spawnSync(h.python, ['-c', script, file], { encoding: 'utf8' });
    const [shape, dtype] = [`(${frames}, 24, 3)`, 'float32'];
    const ok = result.status === 0 && result.stdout.startsWith(`${shape} ${dtype}`);
    h.check(ok, `numpy.load reads the .npy as ${shape} ${dtype}` +
            (ok ? '' : `: ${result.stdout}${result.stderr}`));
    if (ok && firstPose) {
      const values = result.stdout.trim().split(/\s+/).slice(4).map(Number);
      const most = Math.max(...values.map((v, i) => Math.abs(v - firstPose[i])));
      h.check(most <= 1e-5 * Math.max(1, ...firstPose.map(Math.abs)),
            `.npy frame 0 = the pose the page drew at frame 0 (max difference ${most})`);
    }
  };

  return h;
}

// The status of a GET (node's fetch cannot take a private CA).
function httpStatus(url, ca) {
  return new Promise((resolve, reject) => {
    const get = url.protocol === 'https:' ? https.get : http.get;
    const request = get(url, { ca }, (response) => {
      response.resume();
      resolve(response.statusCode);
    });
    request.on('error', reject);
  });
}

async function stopServer(server) {
  if (server.exitCode !== null) return;
  server.kill('SIGTERM');
  const exited = await Promise.race([
    new Promise((resolve) => server.once('exit', () => resolve(true))), sleep(15000, false)]);
  if (!exited) server.kill('SIGKILL');
}

// The page's state through its test hook (web/ui.js, window.bailandoViewer).
export const hook = (page) => page.evaluate(() => {
  const v = window.bailandoViewer;
  return {
    state: v.state, error: v.error, framesReceived: v.framesReceived,
    expectedFrames: v.expectedFrames, summaryFrames: v.summaryFrames,
    currentFrame: v.currentFrame, renderedTime: v.renderedTime, audioTime: v.audioTime,
    playing: v.playing,
    playRequestedAtFrames: v.playRequestedAtFrames, beats: v.beats, codes: v.codes,
    inView: v.dancerInView,
    pose: v.renderedPose(),
  };
});

// Largest distance of a joint between two poses, relative to the pelvis (the whole figure
// drifting is no pose change).
export function poseChange(a, b) {
  let most = 0;
  for (let j = 1; j < 24; ++j) {
    let d2 = 0;
    for (let k = 0; k < 3; ++k) {
      const d = (a[3 * j + k] - a[k]) - (b[3 * j + k] - b[k]);
      d2 += d * d;
    }
    most = Math.max(most, Math.sqrt(d2));
  }
  return most;
}
