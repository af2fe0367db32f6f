// The clocks that say which frame to show. A file: the <audio> element playing it (frame =
// floor(currentTime x 60)), or wall time when the browser cannot play the file. A live take: the
// captured music's time minus the playback delay, so that the dancer runs that far behind the
// music (and a file heard through the same delay agrees with it).

export class FileClock {
  constructor(audio, { onMuted }) {
    this.audio = audio;
    this.onMuted = onMuted;
    this.useAudio = true;
    this.wallOffset = 0;
    this.wallStart = 0;
    this.wallRunning = false;
  }

  time() {
    if (this.useAudio) return this.audio.currentTime;
    return this.wallRunning ? this.wallOffset + (performance.now() - this.wallStart) / 1000
                            : this.wallOffset;
  }

  playing() {
    return this.useAudio ? !this.audio.paused && !this.audio.ended : this.wallRunning;
  }

  play() {
    if (!this.useAudio) {
      if (!this.wallRunning) {
        this.wallStart = performance.now();
        this.wallRunning = true;
      }
      return;
    }
    this.audio.play().catch((e) => {
      if (e.name !== 'NotAllowedError') return;
      // No autoplay with sound before the page had a user gesture: play muted rather than not at all.
      this.audio.muted = true;
      this.audio.play().catch(() => {});
      this.onMuted();
    });
  }

  pause() {
    if (!this.useAudio) {
      this.wallOffset = this.time();
      this.wallRunning = false;
      return;
    }
    this.audio.pause();
  }

  reset() {
    this.wallOffset = 0;
    this.wallRunning = false;
    if (this.useAudio) {
      this.audio.pause();
      this.audio.currentTime = 0;
    }
  }

  // The browser cannot play the file: go on with wall time from where the music was.
  fallBackToWallTime(startIfStopped) {
    const wasPlaying = this.wallRunning;
    this.useAudio = false;
    this.wallOffset = 0;
    if (!wasPlaying && startIfStopped) this.play();
  }
}

export class LiveClock {
  // capture: a PcmCapture (its musicTime()).
  constructor(capture) {
    this.capture = capture;
    this.delay = null;  // seconds the dancer runs behind the music; null until the first chunk
  }

  time() {
    return this.delay === null ? 0 : this.capture.musicTime() - this.delay;
  }

  playing() {
    return this.delay !== null;
  }
}
