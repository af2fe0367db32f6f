// The live source's page half: the microphone (getUserMedia) or a file the page plays, through an
// AudioWorklet (pcm-worklet.js) that hands over 16-bit PCM in about 20 ms chunks. A file can be
// heard delayed (a DelayNode) so that the music and the dancer, who is the stream's delay behind
// it, agree.
const CHUNK_SECONDS = 0.02;
// The longest playback delay (exact mode's lookahead is about 3.5 s).
const MAX_PLAYBACK_DELAY_SECONDS = 10;

export class PcmCapture {
  // source: 'microphone', or a File to play. onPcm(ArrayBuffer of s16le mono samples);
  // onEnded() when a file has played to its end. delayPlayback: a file is not heard until
  // setPlaybackDelay() says by how much to delay it.
  static async start({ source, onPcm, onEnded = () => {}, delayPlayback = false }) {
    const capture = new PcmCapture();
    await capture.open(source, onPcm, onEnded, delayPlayback);
    return capture;
  }

  async open(source, onPcm, onEnded, delayPlayback) {
    if (!window.isSecureContext) {
      // AudioWorklet and getUserMedia exist only there (a browser rule).
      throw new Error('live music needs the page on localhost or over HTTPS');
    }
    this.context = new AudioContext({ latencyHint: 'interactive' });
    await this.context.audioWorklet.addModule(new URL('./pcm-worklet.js', import.meta.url));
    this.worklet = new AudioWorkletNode(this.context, 'pcm-capture', {
      numberOfOutputs: 1,
      processorOptions: { chunkSeconds: CHUNK_SECONDS },
    });
    this.startTime = null;  // the context's time of the first sample sent
    const isFile = source !== 'microphone';
    this.worklet.port.onmessage = (event) => {
      const { pcm, endFrame, silent } = event.data;
      const n = pcm.byteLength / 2;
      if (this.startTime === null) {
        // A file's music starts with its first sound: the silence the graph makes before the
        // element plays is not sent.
        if (isFile && silent) return;
        this.startTime = (endFrame - n) / this.context.sampleRate;
      }
      onPcm(pcm);
    };
    // The worklet's own output is silence; connected, so that the graph runs it.
    const mute = new GainNode(this.context, { gain: 0 });
    this.worklet.connect(mute).connect(this.context.destination);
    if (source === 'microphone') {
      this.stream = await navigator.mediaDevices.getUserMedia({
        audio: { echoCancellation: false, noiseSuppression: false, autoGainControl: false },
      });
      this.input = this.context.createMediaStreamSource(this.stream);
    } else {
      this.url = URL.createObjectURL(source);
      this.element = new Audio(this.url);
      this.element.addEventListener('ended', onEnded);
      this.input = this.context.createMediaElementSource(this.element);
      this.delay = new DelayNode(this.context, { maxDelayTime: MAX_PLAYBACK_DELAY_SECONDS });
      // Until the delay is known, the music is held back as long as it can be (silence).
      this.delay.delayTime.value = delayPlayback ? MAX_PLAYBACK_DELAY_SECONDS : 0;
      this.input.connect(this.delay).connect(this.context.destination);
    }
    this.input.connect(this.worklet);
    await this.context.resume();
    if (this.element) await this.element.play();
  }

  get sampleRate() {
    return this.context.sampleRate;
  }

  // Seconds of music since its first sample was captured, by the audio clock (smooth; the
  // chunks lag it by up to 20 ms).
  musicTime() {
    if (!this.context) return this.stoppedAt || 0;
    if (this.startTime === null) return 0;
    return Math.max(0, this.context.currentTime - this.startTime);
  }

  // How late the music is heard (a file heard through the delay; 0 otherwise).
  heardDelay() {
    return this.delay ? this.delay.delayTime.value : 0;
  }

  // A file's music is heard `seconds` after it is sent (set once: a change would jump).
  setPlaybackDelay(seconds) {
    if (this.delay) this.delay.delayTime.value = Math.min(seconds, MAX_PLAYBACK_DELAY_SECONDS);
  }

  // Ends the capture (and a file's playback); musicTime() stays where it was.
  stop() {
    if (!this.context) return;
    this.stoppedAt = this.musicTime();
    if (this.stream) for (const track of this.stream.getTracks()) track.stop();
    if (this.element) this.element.pause();
    if (this.worklet) this.worklet.port.onmessage = null;
    if (this.context) this.context.close().catch(() => {});
    if (this.url) URL.revokeObjectURL(this.url);
    this.context = null;
  }
}
