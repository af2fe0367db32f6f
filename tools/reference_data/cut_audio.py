#!/usr/bin/python3
"""Cuts an excerpt out of an audio file into a 16-bit PCM WAV or FLAC file.

From a 16-bit PCM source (WAV, FLAC) the cut is lossless: the output holds exactly the source's
integer samples [start, start + frames), same sample rate and channel count. From a lossy source
(e.g. Ogg Vorbis) pass --quantize: the source is decoded by libsndfile to float32 and quantised
as round(x * 32768), clipped to int16 (how the media clip of the original fixtures was made from
Debian's singularity-music package; checked sample for sample).

  cut_audio.py --in SRC --out DST.{wav,flac} --start-frame S --frames N [--quantize]

Needs /usr/bin/python3 with python3-soundfile and python3-numpy.
"""

import argparse
import sys

import numpy as np
import soundfile


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--in", dest="src", required=True)
    p.add_argument("--out", required=True)
    p.add_argument("--start-frame", type=int, default=0)
    p.add_argument("--frames", type=int, required=True)
    p.add_argument("--quantize", action="store_true",
                   help="source is not 16-bit PCM: decode to float32, round(x * 32768) to int16")
    args = p.parse_args()

    info = soundfile.info(args.src)
    if info.subtype != "PCM_16" and not args.quantize:
        sys.exit(f"{args.src}: {info.subtype}; only PCM_16 is cut losslessly (or pass --quantize)")
    if args.start_frame < 0 or args.frames <= 0 or args.start_frame + args.frames > info.frames:
        sys.exit(f"{args.src}: [{args.start_frame}, +{args.frames}) is outside its {info.frames} frames")
    if info.subtype == "PCM_16":
        data, sr = soundfile.read(args.src, dtype="int16", always_2d=True,
                                  start=args.start_frame, frames=args.frames)
    else:
        x, sr = soundfile.read(args.src, dtype="float32", always_2d=True)
        x = x[args.start_frame:args.start_frame + args.frames]
        data = np.clip(np.round(x.astype(np.float64) * 32768.0), -32768, 32767).astype(np.int16)
    out_format = {"wav": "WAV", "flac": "FLAC"}.get(args.out.rsplit(".", 1)[-1].lower())
    if out_format is None:
        sys.exit(f"{args.out}: write .wav or .flac")
    soundfile.write(args.out, data, sr, subtype="PCM_16", format=out_format)
    back, _ = soundfile.read(args.out, dtype="int16", always_2d=True)
    if not np.array_equal(back, data):
        sys.exit(f"{args.out}: the written samples differ from the source's")
    print(f"{args.out}: {out_format} PCM_16 {sr} Hz, {data.shape[1]} ch, frames "
          f"[{args.start_frame}, {args.start_frame + args.frames}) of {args.src}")


if __name__ == "__main__":
    main()
