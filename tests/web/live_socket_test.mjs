// The live WebSocket (GET /v1/live) against the real server binary, from Node (npm ws): a live
// take from a test clip (header at once with live=true, every frame in order, the summary, close
// 1000), the token (as the subprotocol or an Authorization header; none or a wrong one: the JSON
// error and 4401 before anything is sent), each bad input (a first message that is not options
// JSON, binary before the options, PCM that is not whole samples, an oversize message, text after
// the options, a file's input kind, a bad pcm field: the JSON error, then the close code that says
// why), the slot (on a one-slot server a second stream is refused with 4429 and admitted once the
// first socket closes), a foreign Origin and a plain GET refused, the server still serving, and
// the same socket over TLS (wss://, the gateway's certificate).
//
//   node tests/web/live_socket_test.mjs --server build/bin/bailando-server --out DIR
//        [--model DIR (default: models/demo)]
// Run from the repository root.
import fs from 'node:fs';
import path from 'node:path';
import WebSocket from 'ws';

import { createHarness, parseArgs, sleep } from './harness.mjs';

const h = createHarness('web_live_socket_test', parseArgs(process.argv.slice(2)));
const { check, log } = h;

const TOKEN = 'live-socket-test+token/0123=';  // '+', '/' and '=': the subprotocol is base64url
const RATE = 16000;
const PCM_OPTIONS = {
  pcm: { sampleRateHz: RATE, channels: 1, encoding: 'PCM_ENCODING_S16LE' },
  latencyMode: 'LATENCY_MODE_LOW',
};
const CHUNK_BYTES = (RATE / 50) * 2;  // 20 ms of s16le mono
const MAX_MESSAGE_BYTES = 1 << 20;    // the gateway's audio_chunk_bytes (1 MiB)

const bearer = (token) => `bailando.bearer.${Buffer.from(token).toString('base64url')}`;

// One socket: its messages (parsed JSON) as they come, and how it closed.
function connect(base, { protocols = ['bailando.v1', bearer(TOKEN)], headers = {}, origin, ca } = {}) {
  const url = `${base.replace(/^http/, 'ws')}v1/live`;
  const ws = new WebSocket(url, protocols, { headers, origin, ca, maxPayload: 0 });
  const socket = { ws, messages: [], refused: null, openedAt: 0 };
  socket.opened = new Promise((resolve) => {
    ws.on('open', () => {
      socket.openedAt = Date.now();
      resolve(true);
    });
    ws.on('unexpected-response', (request, response) => {
      socket.refused = response.statusCode;
      resolve(false);
    });
    ws.on('error', () => resolve(false));
  });
  socket.closed = new Promise((resolve) => {
    ws.on('close', (code, reason) => resolve({ code, reason: reason.toString() }));
    ws.on('unexpected-response', () => resolve({ code: 0, reason: 'refused' }));
  });
  socket.waitFor = (predicate, ms = 20000) => new Promise((resolve) => {
    const done = () => resolve(socket.messages.find(predicate) || null);
    if (socket.messages.some(predicate)) return done();
    const timer = setTimeout(done, ms);
    ws.on('message', () => {
      if (socket.messages.some(predicate)) {
        clearTimeout(timer);
        done();
      }
    });
    ws.on('close', () => {
      clearTimeout(timer);
      done();
    });
  });
  ws.on('message', (data, isBinary) => {
    socket.messages.push(isBinary ? { binary: data.length } : JSON.parse(data.toString()));
  });
  return socket;
}

// Sends the options and `pcm` in 20 ms messages (as fast as the socket takes them), then the end.
async function sendTake(socket, pcm, options = PCM_OPTIONS) {
  socket.ws.send(JSON.stringify(options));
  for (let i = 0; i < pcm.length; i += CHUNK_BYTES) {
    socket.ws.send(pcm.subarray(i, Math.min(i + CHUNK_BYTES, pcm.length)));
    if (socket.ws.bufferedAmount > 1 << 20) await sleep(5);
  }
  socket.ws.send(Buffer.alloc(0));  // the music ended
}

async function liveTake(base, pcm, what, connectOptions) {
  const socket = connect(base, connectOptions);
  if (!check(await socket.opened, `${what}: the socket opens (selected ${socket.ws.protocol})`)) {
    return null;
  }
  const offered = connectOptions?.protocols ?? ['bailando.v1'];
  check(socket.ws.protocol === (offered.length ? 'bailando.v1' : ''),
        `${what}: the server selects ${offered.length ? 'bailando.v1' : 'no subprotocol'} and ` +
        `never echoes the token ('${socket.ws.protocol}')`);
  const t0 = Date.now();
  await sendTake(socket, pcm);
  const closed = await socket.closed;
  const [first, ...rest] = socket.messages;
  const motions = rest.filter((m) => m.motion).map((m) => m.motion);
  const summary = rest.find((m) => m.summary)?.summary;
  let next = 0;
  let inOrder = true;
  for (const m of motions) {
    inOrder &&= Number(m.firstFrame || 0) === next && m.joints.length === m.numFrames * 72;
    next += m.numFrames;
  }
  log(`${what}: ${socket.messages.length} messages, ${next} frames, close ${closed.code} in ` +
      `${Date.now() - t0} ms`);
  check(first && first.header && first.header.live === true &&
        first.header.featureDelaySeconds > 0 && first.header.skeleton,
        `${what}: the first message is the header, live, with feature_delay_seconds ` +
        `${first?.header?.featureDelaySeconds}`);
  check(motions.length > 1 && inOrder && typeof motions[1].firstFrame === 'string',
        `${what}: ${motions.length} motion chunks in order in protobuf's JSON mapping (int64 as ` +
        'strings, as on the NDJSON route)');
  check(summary && Number(summary.frames) === next && next > 0 &&
        (summary.beatTimesSeconds || []).length > 0,
        `${what}: the summary's ${summary?.frames} frames = the frames sent, ` +
        `${summary?.beatTimesSeconds?.length} beats`);
  check(closed.code === 1000, `${what}: closed with 1000 after the summary (${closed.code})`);
  return next;
}

// A socket the server must refuse: its JSON error and close code.
async function refused(base, what, { send = () => {}, code, status, pattern, connectOptions }) {
  const socket = connect(base, connectOptions);
  await socket.opened;
  await send(socket.ws);
  const closed = await socket.closed;
  const error = socket.messages.find((m) => m.error)?.error;
  check(error && error.code === status && pattern.test(error.message) && closed.code === code,
        `${what}: ${error ? `${error.code} "${error.message}"` : 'no JSON error'}, then close ` +
        `${closed.code} ${closed.reason} (want ${status}, ${code})`);
}

async function main() {
  const binary = path.resolve(h.args.server || 'build/bin/bailando-server');
  const tokens = path.join(h.outDir, 'tokens.txt');
  fs.writeFileSync(tokens, `# the live socket test's token\n${TOKEN}\n`);
  const server = await h.startServer(binary, path.resolve(h.args.model || 'models/demo'), [
    '--max_active_streams=1', '--max_queued_streams=0', `--auth_tokens_file=${tokens}`,
  ]);
  const base = server.base;
  const pcm = fs.readFileSync(h.convertAudio('tests/data/audio/synth120.flac',
                                             { rate: RATE, format: 's16' }));
  log(`music: ${(pcm.length / 2 / RATE).toFixed(2)} s of s16le at ${RATE} Hz`);

  await liveTake(base, pcm, 'a live take (token as the subprotocol)');
  await liveTake(base, pcm.subarray(0, RATE * 2 * 3), 'a live take (Authorization header)', {
    protocols: [], headers: { Authorization: `Bearer ${TOKEN}` },
  });

  // The token: none, or a wrong one, is refused before any message is sent.
  await refused(base, 'no token', {
    connectOptions: { protocols: ['bailando.v1'] }, code: 4401, status: 'UNAUTHENTICATED',
    pattern: /./,
  });
  await refused(base, 'a wrong token', {
    connectOptions: { protocols: ['bailando.v1', bearer('not-the-token-0123456789')] },
    code: 4401, status: 'UNAUTHENTICATED', pattern: /./,
  });

  // Bad input: the JSON error, then the close code that says why.
  const options = JSON.stringify(PCM_OPTIONS);
  const cases = [
    ['a first message that is not JSON', (ws) => ws.send('hello'), 1007, /not GenerateOptions/],
    ['a first message that is JSON but no options', (ws) => ws.send('{"shfit": 3}'), 1007,
     /not GenerateOptions/],
    ['binary before the options', (ws) => ws.send(Buffer.alloc(640)), 1003, /before the options/],
    ['PCM that is not whole samples', (ws) => {
      ws.send(options);
      ws.send(Buffer.alloc(641));
    }, 1007, /not a whole number of samples/],
    ['an oversize message', (ws) => {
      ws.send(options);
      ws.send(Buffer.alloc(MAX_MESSAGE_BYTES + 2));
    }, 1009, /passes the limit/],
    ['text after the options', (ws) => {
      ws.send(options);
      ws.send('more options');
    }, 1003, /text message after the options/],
    ["a file's input kind", (ws) => ws.send(JSON.stringify({ ...PCM_OPTIONS, input: 'INPUT_KIND_AUDIO' })),
     4400, /INPUT_KIND_PCM/],
    ['a bad pcm field (the service refuses it)',
     (ws) => ws.send(JSON.stringify({ pcm: { ...PCM_OPTIONS.pcm, sampleRateHz: 5 } })), 4400,
     /sample_rate_hz/],
  ];
  for (const [what, send, code, pattern] of cases) {
    await refused(base, what, { send, code, status: 'INVALID_ARGUMENT', pattern });
  }

  // The slot: a one-slot server refuses a second stream while the first runs, and admits the
  // next one as soon as the first socket closes.
  const first = connect(base);
  await first.opened;
  first.ws.send(options);
  first.ws.send(pcm.subarray(0, RATE * 2));
  check(Boolean(await first.waitFor((m) => m.header)), 'a first stream holds the only slot');
  await refused(base, 'a second stream while the slot is taken', {
    send: (ws) => ws.send(options), code: 4429, status: 'RESOURCE_EXHAUSTED', pattern: /./,
  });
  first.ws.close(1000);
  const closedAt = Date.now();
  await first.closed;
  const next = connect(base);
  await next.opened;
  next.ws.send(options);
  const admitted = await next.waitFor((m) => m.header || m.error);
  check(admitted && admitted.header,
        `the next stream is admitted once the first socket closed (${Date.now() - closedAt} ms ` +
        `from the close to its header${admitted?.error ? `; got ${admitted.error.code}` : ''})`);
  next.ws.close(1000);
  await next.closed;

  // Not a WebSocket, or from another site's page.
  const plain = await fetch(new URL('v1/live', base));
  const plainBody = await plain.json().catch(() => ({}));
  check(plain.status === 426 && plainBody.error,
        `a plain GET /v1/live: ${plain.status} ${JSON.stringify(plainBody).slice(0, 100)}`);
  const foreign = connect(base, { origin: 'https://elsewhere.example' });
  await foreign.opened;
  check(foreign.refused === 403, `a socket from another Origin is refused (HTTP ${foreign.refused})`);

  // After all that the server serves, and the slot is free.
  const ready = await fetch(new URL('readyz', base));
  check(ready.ok, `the server still serves (/readyz ${ready.status})`);
  await liveTake(base, pcm.subarray(0, RATE * 2 * 3), 'a live take after the bad input');

  // With TLS: the socket is wss:// on the gateway's HTTPS port, with the same certificate.
  const ca = fs.readFileSync('tests/data/tls/ca.pem');
  const tls = await h.startServer(binary, path.resolve(h.args.model || 'models/demo'), [
    '--tls_cert_file=tests/data/tls/server.pem', '--tls_key_file=tests/data/tls/server.key',
  ], { label: 'tls-server', ca });
  await liveTake(tls.base, pcm.subarray(0, RATE * 2 * 3), 'a live take over TLS (wss)',
                 { protocols: ['bailando.v1'], ca });
  await h.finish();
}

main().catch((e) => h.fatal(e.stack || String(e)));
