// A take: the dance as it arrives, whatever brought it (the NDJSON route for a file, the live
// socket for a microphone or a file played live). Messages are GenerateResponse in protobuf's JSON
// mapping: {"header": ...}, {"motion": ...}..., {"summary": ...}, or {"error": {code, message}}.
export const FPS = 60;
export const JOINTS = 24;
export const FLOATS_PER_FRAME = JOINTS * 3;

export class Take {
  // live: the music is streamed as it plays (the header comes at once, frames follow the music).
  constructor({ live = false } = {}) {
    this.live = live;
    this.state = 'connecting';  // connecting | streaming | done | stopped | error
    this.error = null;
    this.header = null;
    this.summary = null;
    this.frames = new Float32Array(0);  // (capacity, 24, 3) metres, +y up
    this.framesReceived = 0;
    this.expectedFrames = 0;
    this.summaryFrames = 0;
    this.codesUp = [];
    this.codesDown = [];
    this.beats = [];  // seconds of music, sorted
    this.startedAt = performance.now();
    // Live takes: each motion chunk's delay, seconds from the capture of its first frame's music
    // to the chunk's arrival.
    this.delays = [];
  }

  streaming() {
    return this.state === 'connecting' || this.state === 'streaming';
  }

  // Takes one message. Returns what it was ('header', 'first-motion', 'motion', 'summary') or
  // throws an Error saying what is wrong with the stream. `musicSeconds`: for a live take, how
  // much music had been captured when the message arrived.
  handle(message, musicSeconds = 0) {
    if (message.error) throw new StreamError(message.error);
    if (message.header) return this.onHeader(message.header);
    if (message.motion) return this.onMotion(message.motion, musicSeconds);
    if (message.summary) return this.onSummary(message.summary);
    return 'other';
  }

  onHeader(header) {
    this.header = header;
    this.expectedFrames = Number(header.expectedFrames || 0);
    const parents = header.skeleton && header.skeleton.parents;
    if (!parents || parents.length !== JOINTS) {
      throw new Error(`The stream's header has no 24-joint skeleton (parents: ${parents ? parents.length : 'none'}).`);
    }
    this.frames = new Float32Array(Math.max(this.expectedFrames, 8 * FPS) * FLOATS_PER_FRAME);
    this.state = 'streaming';
    return 'header';
  }

  onMotion(motion, musicSeconds) {
    if (!this.header) throw new Error('A motion chunk came before the header.');
    const first = Number(motion.firstFrame || 0);
    const count = Number(motion.numFrames || 0);
    const joints = motion.joints || [];
    if (first !== this.framesReceived) {
      throw new Error(`Frames out of order: expected frame ${this.framesReceived}, got ${first}.`);
    }
    if (joints.length !== count * FLOATS_PER_FRAME) {
      throw new Error(`A motion chunk of ${count} frames has ${joints.length} joint values (want ${count * FLOATS_PER_FRAME}).`);
    }
    const needed = (first + count) * FLOATS_PER_FRAME;
    if (needed > this.frames.length) {
      const grown = new Float32Array(Math.max(needed, this.frames.length * 2));
      grown.set(this.frames.subarray(0, this.framesReceived * FLOATS_PER_FRAME));
      this.frames = grown;
    }
    this.frames.set(joints, first * FLOATS_PER_FRAME);
    this.framesReceived += count;
    for (const code of motion.codesUp || []) this.codesUp.push(code);
    for (const code of motion.codesDown || []) this.codesDown.push(code);
    for (const beat of motion.beatTimesSeconds || []) this.beats.push(Number(beat));
    if (this.live && count > 0) this.delays.push(musicSeconds - first / FPS);
    if (first === 0 && count > 0) return 'first-motion';
    return 'motion';
  }

  onSummary(summary) {
    this.summary = summary;
    this.summaryFrames = Number(summary.frames || 0);
    this.beats = (summary.beatTimesSeconds || []).map(Number).sort((a, b) => a - b);
    if (this.summaryFrames !== this.framesReceived) {
      throw new Error(`The summary says ${this.summaryFrames} frames, but ${this.framesReceived} arrived.`);
    }
    this.state = 'done';
    return 'summary';
  }

  // The pose of frame f ((24, 3) floats, a view into the buffer).
  pose(f) {
    return this.frames.subarray(f * FLOATS_PER_FRAME, (f + 1) * FLOATS_PER_FRAME);
  }

  // A live take's beats are committed one period after they sound (docs/music-frontend.md), by
  // when a dancer the stream's delay behind the music has passed them: the next `count` beats
  // after the last committed one, at the median of the last few intervals (none before two).
  predictedBeats(count = 4) {
    const n = this.beats.length;
    if (!this.live || n < 2) return [];
    const intervals = [];
    for (let i = Math.max(1, n - 4); i < n; ++i) intervals.push(this.beats[i] - this.beats[i - 1]);
    intervals.sort((a, b) => a - b);
    const period = intervals[Math.floor(intervals.length / 2)];
    if (!(period > 0)) return [];
    return Array.from({ length: count }, (_, k) => this.beats[n - 1] + (k + 1) * period);
  }

  // The live delay so far: {latest, median, max} seconds, or null before the first chunk.
  delayStats() {
    if (this.delays.length === 0) return null;
    const sorted = [...this.delays].sort((a, b) => a - b);
    return {
      latest: this.delays[this.delays.length - 1],
      median: sorted[Math.floor(sorted.length / 2)],
      max: sorted[sorted.length - 1],
    };
  }

  // Whether the downloads can be made: frames, and as many codes of each half (or none).
  exportable() {
    return this.framesReceived > 0 && this.codesUp.length === this.codesDown.length;
  }
}

// An {"error": {code, message}} the server sent in the stream.
export class StreamError extends Error {
  constructor(error) {
    super(error.message || 'no message');
    this.code = error.code || 'ERROR';
  }
}
