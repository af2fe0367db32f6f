// The live source's audio-thread half (an AudioWorkletProcessor, loaded by capture.js): mixes
// its input to mono and posts it to the page as 16-bit PCM (s16le: every platform a browser runs
// on is little-endian), in batches of processorOptions.chunkSeconds (about 20 ms) at the
// context's sample rate.
class PcmCaptureProcessor extends AudioWorkletProcessor {
  constructor(options) {
    super();
    this.chunk = Math.max(128, Math.round(sampleRate * options.processorOptions.chunkSeconds));
    this.buffer = new Int16Array(this.chunk);
    this.filled = 0;
  }

  process(inputs) {
    const channels = inputs[0];
    if (!channels || channels.length === 0) return true;  // nothing connected yet: no music
    const n = channels[0].length;
    for (let i = 0; i < n; ++i) {
      let sum = 0;
      for (const channel of channels) sum += channel[i];
      const v = Math.max(-1, Math.min(1, sum / channels.length));
      this.buffer[this.filled++] = Math.round(v < 0 ? v * 32768 : v * 32767);
      if (this.filled === this.chunk) {
        this.port.postMessage(this.buffer.buffer, [this.buffer.buffer]);
        this.buffer = new Int16Array(this.chunk);
        this.filled = 0;
      }
    }
    return true;
  }
}

registerProcessor('pcm-capture', PcmCaptureProcessor);
