// The live source's audio-thread half (an AudioWorkletProcessor, loaded by capture.js): mixes
// its input to mono and posts it to the page as 16-bit PCM (s16le: every platform a browser runs
// on is little-endian), in batches of processorOptions.chunkSeconds (about 20 ms) at the
// context's sample rate: {pcm: ArrayBuffer, endFrame: the context's frame after its last sample,
// silent: whether every sample is 0}.
class PcmCaptureProcessor extends AudioWorkletProcessor {
  constructor(options) {
    super();
    this.chunk = Math.max(128, Math.round(sampleRate * options.processorOptions.chunkSeconds));
    this.buffer = new Int16Array(this.chunk);
    this.filled = 0;
    this.silent = true;
  }

  process(inputs) {
    const channels = inputs[0];
    if (!channels || channels.length === 0) return true;  // nothing connected yet: no music
    const n = channels[0].length;
    for (let i = 0; i < n; ++i) {
      // (currentFrame: the context's frame of this render quantum's first sample)
      let sum = 0;
      for (const channel of channels) sum += channel[i];
      const v = Math.max(-1, Math.min(1, sum / channels.length));
      const sample = Math.round(v < 0 ? v * 32768 : v * 32767);
      this.buffer[this.filled++] = sample;
      if (sample !== 0) this.silent = false;
      if (this.filled === this.chunk) {
        const pcm = this.buffer.buffer;
        this.port.postMessage({ pcm, endFrame: currentFrame + i + 1, silent: this.silent }, [pcm]);
        this.buffer = new Int16Array(this.chunk);
        this.filled = 0;
        this.silent = true;
      }
    }
    return true;
  }
}

registerProcessor('pcm-capture', PcmCaptureProcessor);
