#!/usr/bin/python3
"""Compares two reference-data folders array by array (max |difference| per array).

Either side may use the compact layout of tests/data (features.npy slices instead of mfcc.npy,
mfcc_delta.npy, chroma_cqt.npy, onset_env.npy, beats_onehot.npy and tempogram.npy; audio.npy
possibly only as meta.json's audio_sha256): those arrays are rebuilt from features.npy before
comparing. Works on a feature clip folder (features/<clip>, features60/<clip>) or on
bailando-tiny/. Prints one line per array and exits 1 if shapes differ, an array is missing on
one side, or a difference exceeds --atol (default 0: bit-exact).

  compare_reference.py A B [--atol X] [--only-common]
"""

import argparse
import hashlib
import json
import os
import sys

import numpy as np

FEATURE_SLICES = {
    "mfcc": (0, 20),
    "mfcc_delta": (20, 40),
    "chroma_cqt": (40, 52),
    "onset_env": (52, 53),
    "beats_onehot": (53, 54),
    "tempogram": (54, 438),
}


def load(folder):
    arrays = {}
    for name in sorted(os.listdir(folder)):
        if name.endswith(".npy"):
            arrays[name[:-4]] = np.load(os.path.join(folder, name))
    meta = {}
    if os.path.exists(os.path.join(folder, "meta.json")):
        with open(os.path.join(folder, "meta.json")) as f:
            meta = json.load(f)
    if "features" in arrays:
        feats = arrays["features"]
        for name, (a, b) in FEATURE_SLICES.items():
            if name not in arrays:
                part = feats[:, a:b].T
                arrays[name] = part[0] if b - a == 1 else part
    return arrays, meta


def sha(a):
    return hashlib.sha256(np.ascontiguousarray(a, dtype="<f4").tobytes()).hexdigest()


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("a")
    p.add_argument("b")
    p.add_argument("--atol", type=float, default=0.0)
    p.add_argument("--only-common", action="store_true", help="ignore arrays present on one side only")
    args = p.parse_args()
    A, meta_a = load(args.a)
    B, meta_b = load(args.b)
    bad = False
    for name in sorted(set(A) | set(B)):
        if name not in A or name not in B:
            side = args.b if name not in B else args.a
            if name == "audio" and ("audio_sha256" in meta_a or "audio_sha256" in meta_b):
                present = A.get("audio", B.get("audio"))
                want = meta_a.get("audio_sha256") or meta_b.get("audio_sha256")
                ok = sha(present) == want
                print(f"{name:18s} sha256 of float32 LE bytes {'matches' if ok else 'DIFFERS'}")
                bad |= not ok
                continue
            if not args.only_common:
                print(f"{name:18s} missing in {side}")
                bad = True
            continue
        a, b = A[name], B[name]
        if a.shape != b.shape:
            print(f"{name:18s} shape {a.shape} vs {b.shape}")
            bad = True
            continue
        if a.size == 0:
            print(f"{name:18s} {str(a.shape):14s} empty on both sides")
            continue
        if a.dtype.kind in "iub" and b.dtype.kind in "iub":
            diff = float(np.max(np.abs(a.astype(np.int64) - b.astype(np.int64))))
        else:
            diff = float(np.max(np.abs(a.astype(np.float64) - b.astype(np.float64))))
        peak = float(np.max(np.abs(b.astype(np.float64))))
        exact = np.array_equal(a, b)
        print(f"{name:18s} {str(a.shape):14s} {str(a.dtype):8s} {str(b.dtype):8s} max|diff| {diff:.3g}"
              f"  (max|ref| {peak:.3g}){'  bit-exact' if exact else ''}")
        bad |= diff > args.atol
    for key in sorted((set(meta_a) & set(meta_b)) - {"shapes", "versions", "input", "resampler",
                                                       "cqt_resampler", "arrays", "stored_dtypes",
                                                       "feature_slices", "float32_rounding_max_abs",
                                                       "audio_sha256", "sources"}):
        if meta_a[key] != meta_b[key]:
            print(f"meta {key}: {meta_a[key]!r} vs {meta_b[key]!r}")
            bad = True
    sys.exit(1 if bad else 0)


if __name__ == "__main__":
    main()
