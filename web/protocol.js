// The server's two streaming transports, as the page uses them: POST v1/generate (a file up,
// NDJSON down: one GenerateResponse a line) and the live WebSocket v1/live (GenerateOptions as
// JSON, then binary PCM up; one GenerateResponse per text message down; docs/service.md).

// Headers for an API request with the bearer token (if any).
export function authHeaders(token) {
  return token ? { Authorization: `Bearer ${token}` } : {};
}

// The API's error {"code", "message"} as one line for people.
export function describeError(code, message, status) {
  let text = `${code || 'ERROR'}: ${message || 'no message'}`;
  if (status === 401 || code === 'UNAUTHENTICATED') text += ' (set the bearer token under “Server access”)';
  if (status === 429 || code === 'RESOURCE_EXHAUSTED') text += ' (the server is busy: try again in a moment)';
  return text;
}

// An error response's body {"error": {...}} as one line (or its status and text).
export async function errorFromResponse(response) {
  let text = '';
  try {
    text = await response.text();
    const body = JSON.parse(text);
    if (body && body.error) return describeError(body.error.code, body.error.message, response.status);
  } catch (e) {
    // not JSON: show the text
  }
  return `HTTP ${response.status} ${response.statusText}${text ? `: ${text.slice(0, 300)}` : ''}`;
}

// POST v1/generate?query with `file` as the body; calls onMessage(message) for each line until
// it returns false or the stream ends. Throws HttpError for an error response, SyntaxError for a
// line that is not JSON, and fetch's errors (AbortError after `signal`).
export async function streamGenerate({ file, query, token, signal, onMessage }) {
  const response = await fetch(`v1/generate${query ? `?${query}` : ''}`, {
    method: 'POST',
    body: file,
    headers: { 'Content-Type': file.type || 'application/octet-stream', ...authHeaders(token) },
    signal,
  });
  if (!response.ok) throw new HttpError(await errorFromResponse(response));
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
      if (line && onMessage(JSON.parse(line)) === false) return;
    }
    buffer = buffer.slice(start);
  }
  if (buffer.trim()) onMessage(JSON.parse(buffer));
}

export class HttpError extends Error {}

// The subprotocol that carries the token (a browser cannot set headers on a WebSocket): the
// token's UTF-8 in base64url without padding.
function bearerProtocol(token) {
  const bytes = new TextEncoder().encode(token);
  const base64 = btoa(String.fromCharCode(...bytes));
  return `bailando.bearer.${base64.replace(/\+/g, '-').replace(/\//g, '_').replace(/=+$/, '')}`;
}

// One live Generate call over v1/live. `options`: GenerateOptions as JSON (with pcm), sent once
// the socket opens. Callbacks: onOpen(), onMessage(message), onClose(code, reason) (code 1000:
// the stream ended after its summary; 4000 + an HTTP status, 1003, 1007, 1009: after an error
// message; 1006: the connection broke or was refused).
export class LiveSocket {
  constructor({ options, token, onOpen = () => {}, onMessage, onClose }) {
    const url = new URL('v1/live', window.location.href);
    url.protocol = url.protocol === 'https:' ? 'wss:' : 'ws:';
    const protocols = ['bailando.v1'];
    if (token) protocols.push(bearerProtocol(token));
    this.ws = new WebSocket(url, protocols);
    this.ws.binaryType = 'arraybuffer';
    this.ws.addEventListener('open', () => {
      this.ws.send(JSON.stringify(options));
      onOpen();
    });
    this.ws.addEventListener('message', (event) => {
      if (typeof event.data === 'string') onMessage(JSON.parse(event.data));
    });
    this.ws.addEventListener('close', (event) => onClose(event.code, event.reason));
  }

  open() {
    return this.ws.readyState === WebSocket.OPEN;
  }

  // PCM samples (an ArrayBuffer of whole samples in the options' format).
  send(pcm) {
    if (this.open()) this.ws.send(pcm);
  }

  // The music ended: the server sends the rest of the dance and its summary, then closes.
  end() {
    if (this.open()) this.ws.send(new ArrayBuffer(0));
  }

  // Stop: ends the call at once (the server cancels it and frees its slot).
  close() {
    if (this.ws.readyState === WebSocket.CONNECTING || this.open()) this.ws.close(1000, 'stop');
  }
}
