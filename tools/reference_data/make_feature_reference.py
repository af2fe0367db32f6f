#!/usr/bin/python3
"""Reference dumps of Bailando's 438-d music features for one audio clip, both profiles.

Runs Bailando's own feature code (`extractor.py` and the `extract_acoustic_feature` functions of
`_prepro_aistpp_music.py` (7.5 fps, sr 3840.0, 5 CQT octaves) and `_prepro_aistpp.py` (60 fps,
sr 30720, 7 octaves), taken from a checkout of the original repository) on librosa 0.8.1 (a
checkout of its git tag), fed by an emulation of essentia's MonoLoader:

  * decode with libsndfile (python3-soundfile), stereo -> (L + R) * 0.5 in float32;
  * libsamplerate SRC_SINC_MEDIUM_QUALITY (through ctypes) at the ratio float32(out)/float32(in),
    in 4096-sample src_process calls, the remaining partial chunk with end_of_input (no such call
    when the length is a multiple of 4096, as in essentia); equal rates copy the signal;
  * the CQT's 2:1 decimator uses resampy 0.2.2's `kaiser_fast` table (the table shipped in resampy
    0.2.2, loaded from a checkout with --resampy-src, or rebuilt from its published parameters)
    through the installed resampy's interpolator.

Writes OUT/features/<clip>/ (7.5 fps) and OUT/features60/<clip>/ (60 fps): .npy dumps and a
meta.json. `--layout fixture` writes every array in the dtype the original code produces (the
form of the original reference fixtures); `--layout compact` (the default) writes the project's
tests/data form: no separately stored slices of features.npy, float64 arrays as float32 where the
test tolerance allows, and `meta.json["arrays"]` listing the stored arrays. See
tests/data/README.md for the commands that made the project's data.

Needs Debian 12's /usr/bin/python3 with python3-numpy python3-scipy python3-numba python3-sklearn
python3-audioread python3-soundfile python3-resampy python3-pooch python3-joblib
python3-decorator, and libsamplerate0.
"""

import argparse
import ast
import contextlib
import ctypes
import ctypes.util
import hashlib
import io
import json
import os
import subprocess
import sys

import numpy as np

PROFILES = {
    # name: (folder, essentia sampleRate as the prepro passes it, Bailando script, n_octaves)
    "7.5": ("features", 15360 * 2 / 8, "_prepro_aistpp_music.py", 5),
    "60": ("features60", 15360 * 2, "_prepro_aistpp.py", 7),
}

# The six groups of features.npy (columns), which the compact layout does not store separately.
FEATURE_SLICES = {
    "mfcc": (0, 20),
    "mfcc_delta": (20, 40),
    "chroma_cqt": (40, 52),
    "onset_env": (52, 53),
    "beats_onehot": (53, 54),
    "tempogram": (54, 438),
}

# Largest error the project's tests accept per array (absolute; beat scores relative to their
# peak). The compact layout stores a float64 array as float32 only when the rounding stays at
# most 1/10 of this.
TEST_TOLERANCE = {
    "features": 1e-6,  # the tightest group tolerance (tempogram); mfcc etc. are float32 anyway
    "tempo_acf_mean": 1e-6,
}

INTERMEDIATES = ["melspe_db", "harmonic", "percussive", "cqt_mag", "onset_melspec_db"]


# --------------------------------------------------------------------------------------------
# librosa 0.8.1 on numpy 1.24, resampy 0.2.2's kaiser_fast table


def restore_numpy_aliases():
    """librosa 0.8.1 uses np.float, np.int, np.complex, np.bool (removed in numpy 1.24)."""
    for name, value in (("float", float), ("int", int), ("complex", complex), ("bool", bool)):
        if name not in np.__dict__:
            setattr(np, name, value)


def resampy_022_kaiser_fast(resampy_src):
    """(half_window, precision, rolloff) of resampy 0.2.2's `kaiser_fast`."""
    if resampy_src:
        data = np.load(os.path.join(resampy_src, "resampy", "data", "kaiser_fast.npz"))
        return data["half_window"], int(data["precision"]), float(data["rolloff"])
    # resampy 0.2.2 filters.py: 16 zero crossings, precision 2**9, Kaiser beta 8.555504641634386,
    # rolloff 0.85, built by sinc_window (Kaiser taper from scipy.signal.kaiser).
    import scipy.signal

    num_zeros, precision, rolloff, beta = 16, 512, 0.85, 8.555504641634386
    n = precision * num_zeros
    sinc_win = rolloff * np.sinc(rolloff * np.linspace(0, num_zeros, num=n + 1, endpoint=True))
    taper = scipy.signal.get_window(("kaiser", beta), 2 * n + 1, fftbins=False)[n:]
    return taper * sinc_win, precision, rolloff


def import_librosa(librosa_src, kaiser_fast):
    restore_numpy_aliases()
    import resampy

    # librosa reads the filter's rolloff at import (BW_FASTEST), so install the table first.
    resampy.filters.FILTER_CACHE["kaiser_fast"] = kaiser_fast
    sys.path.insert(0, os.path.abspath(librosa_src))
    import librosa

    if librosa.__version__ != "0.8.1":
        sys.exit(f"--librosa-src holds librosa {librosa.__version__}, need 0.8.1")
    if not os.path.abspath(librosa.__file__).startswith(os.path.abspath(librosa_src)):
        sys.exit(f"imported librosa from {librosa.__file__}, not from --librosa-src")
    return librosa, resampy


# --------------------------------------------------------------------------------------------
# essentia MonoLoader emulation


class SrcData(ctypes.Structure):
    _fields_ = [
        ("data_in", ctypes.POINTER(ctypes.c_float)),
        ("data_out", ctypes.POINTER(ctypes.c_float)),
        ("input_frames", ctypes.c_long),
        ("output_frames", ctypes.c_long),
        ("input_frames_used", ctypes.c_long),
        ("output_frames_gen", ctypes.c_long),
        ("end_of_input", ctypes.c_int),
        ("src_ratio", ctypes.c_double),
    ]


def libsamplerate():
    lib = ctypes.CDLL(ctypes.util.find_library("samplerate") or "libsamplerate.so.0")
    lib.src_new.restype = ctypes.c_void_p
    lib.src_new.argtypes = [ctypes.c_int, ctypes.c_int, ctypes.POINTER(ctypes.c_int)]
    lib.src_process.restype = ctypes.c_int
    lib.src_process.argtypes = [ctypes.c_void_p, ctypes.POINTER(SrcData)]
    lib.src_delete.restype = ctypes.c_void_p
    lib.src_delete.argtypes = [ctypes.c_void_p]
    lib.src_get_version.restype = ctypes.c_char_p
    lib.src_strerror.restype = ctypes.c_char_p
    lib.src_strerror.argtypes = [ctypes.c_int]
    return lib


SRC_SINC_MEDIUM_QUALITY = 1
ESSENTIA_CHUNK = 4096


def essentia_resample(x, ratio):
    """essentia streaming Resample: 4096-sample src_process calls, then the rest with
    end_of_input; output room as essentia acquires it."""
    lib = libsamplerate()
    err = ctypes.c_int(0)
    state = lib.src_new(SRC_SINC_MEDIUM_QUALITY, 1, ctypes.byref(err))
    if not state:
        raise RuntimeError(lib.src_strerror(err.value).decode())
    x = np.ascontiguousarray(x, dtype=np.float32)
    out = []
    delay = np.float32(0.0)  # essentia's `Real _delay`

    def process(pos, n, end_of_input):
        nonlocal delay
        room = int(ratio * n + 100 + int(delay)) if end_of_input else int(ratio * ESSENTIA_CHUNK) + 100
        buf = np.zeros(room, dtype=np.float32)
        d = SrcData()
        d.data_in = x[pos:].ctypes.data_as(ctypes.POINTER(ctypes.c_float))
        d.data_out = buf.ctypes.data_as(ctypes.POINTER(ctypes.c_float))
        d.input_frames, d.output_frames = n, room
        d.end_of_input = 1 if end_of_input else 0
        d.src_ratio = ratio
        rc = lib.src_process(state, ctypes.byref(d))
        if rc != 0:
            raise RuntimeError(lib.src_strerror(rc).decode())
        if d.input_frames_used == 0:
            raise RuntimeError("libsamplerate consumed no input")
        delay = np.float32(float(delay) + (float(np.float32(d.input_frames_used)) * ratio
                                           - float(np.float32(d.output_frames_gen))))
        out.append(buf[: d.output_frames_gen].copy())
        return d.input_frames_used

    try:
        pos = 0
        while len(x) - pos >= ESSENTIA_CHUNK:
            pos += process(pos, ESSENTIA_CHUNK, False)
        while len(x) - pos > 0:
            pos += process(pos, len(x) - pos, True)
    finally:
        lib.src_delete(state)
    return np.concatenate(out) if out else np.zeros(0, np.float32)


def mono_loader(path, sample_rate):
    """essentia.standard.MonoLoader(filename=path, sampleRate=sample_rate)(), and facts for meta."""
    import soundfile

    data, sr_in = soundfile.read(path, dtype="float32", always_2d=True)
    channels = data.shape[1]
    if channels == 1:
        mono = data[:, 0].copy()
    elif channels == 2:
        mono = (data[:, 0] + data[:, 1]) * np.float32(0.5)
    else:
        raise SystemExit(f"{path}: {channels} channels (MonoLoader takes 1 or 2)")
    info = {"source_sr": int(sr_in), "source_channels": int(channels),
            "source_samples": int(data.shape[0])}
    ratio = float(np.float32(sample_rate) / np.float32(sr_in))
    if ratio == 1.0:
        audio = mono
        info["resampler"] = f"none (already {int(sample_rate)} Hz)"
    else:
        audio = essentia_resample(mono, ratio)
        version = libsamplerate().src_get_version().decode()
        info["src_ratio"] = ratio
        info["resampler"] = (f"{version} SRC_SINC_MEDIUM_QUALITY, essentia-style "
                             f"{ESSENTIA_CHUNK} chunks")
    return np.asarray(audio, dtype=np.float32), info


# --------------------------------------------------------------------------------------------
# Bailando's extractor with recorded intermediates


def bailando_extract_function(bailando_src, script, extractor):
    """The `extract_acoustic_feature` function of a Bailando prepro script, compiled alone (the
    scripts import essentia, smplx and the AIST++ API at module level)."""
    path = os.path.join(bailando_src, script)
    with open(path) as f:
        tree = ast.parse(f.read(), path)
    fn = [n for n in tree.body if isinstance(n, ast.FunctionDef) and n.name == "extract_acoustic_feature"]
    if len(fn) != 1:
        raise SystemExit(f"{path}: no extract_acoustic_feature()")
    namespace = {"np": np, "extractor": extractor}
    exec(compile(ast.Module(body=fn, type_ignores=[]), path, "exec"), namespace)
    return namespace["extract_acoustic_feature"]


@contextlib.contextmanager
def patched(module, name, wrapper_factory):
    original = module.__dict__[name]
    module.__dict__[name] = wrapper_factory(original)
    try:
        yield
    finally:
        module.__dict__[name] = original


def recorder(log, key):
    def factory(original):
        def wrapper(*args, **kwargs):
            result = original(*args, **kwargs)
            log.setdefault(key, []).append((args, kwargs, result))
            return result
        return wrapper
    return factory


def run_profile(librosa, resampy, bailando_src, profile, audio):
    """Runs the original extractor on `audio`; returns (arrays, facts)."""
    folder, sr, script, n_octaves = PROFILES[profile]
    sys.path.insert(0, os.path.abspath(bailando_src))
    try:
        from extractor import FeatureExtractor
    finally:
        sys.path.pop(0)
    extractor = FeatureExtractor()
    extract = bailando_extract_function(bailando_src, script, extractor)

    import librosa.beat as lbeat
    import librosa.core.constantq as lcqt
    import librosa.feature.spectral as lspectral

    with contextlib.redirect_stdout(io.StringIO()):
        features = extract(audio, sr)

    # The same calls again, one by one, to keep every intermediate (the functions are
    # deterministic; the assembled result is checked against the original function's). The
    # wrappers record what librosa computes inside chroma_cqt and beat_track.
    log = {}
    with contextlib.ExitStack() as stack:
        stack.enter_context(patched(lcqt, "estimate_tuning", recorder(log, "tuning")))
        stack.enter_context(patched(lspectral, "cqt", recorder(log, "cqt")))
        stack.enter_context(patched(lbeat, "__beat_local_score", recorder(log, "localscore")))
        stack.enter_context(patched(lbeat, "__beat_track_dp", recorder(log, "dp")))
        stack.enter_context(patched(lbeat, "__last_beat", recorder(log, "last_beat")))
        stack.enter_context(patched(resampy, "resample", recorder(log, "resample")))
        stack.enter_context(contextlib.redirect_stdout(io.StringIO()))
        melspe_db = extractor.get_melspectrogram(audio, sr)
        mfcc = extractor.get_mfcc(melspe_db)
        mfcc_delta = extractor.get_mfcc_delta(mfcc)
        harmonic, percussive = extractor.get_hpss(audio)
        chroma_cqt = extractor.get_chroma_cqt(harmonic, sr, octave=n_octaves)
        onset_env = extractor.get_onset_strength(percussive, sr)
        tempogram = extractor.get_tempogram(onset_env, sr)
        beats_onehot = extractor.get_onset_beat(onset_env, sr)[0].reshape(-1)
    # get_onset_beat drops the tempo; the same beat_track call for it.
    bpm, beat_frames = librosa.beat.beat_track(onset_envelope=onset_env, sr=sr)
    # Beat tracking's tempo autocorrelation (beat.tempo: tempogram over ac_size = 8 s, mean over
    # frames); computed here because beat_track skips it when the onset is all 0.
    win = librosa.core.time_to_frames(8.0, sr=sr, hop_length=512).item()
    tempo_acf_mean = np.mean(
        librosa.feature.tempogram(onset_envelope=onset_env, sr=sr, hop_length=512, win_length=win),
        axis=1)
    # onset_strength's dB mel spectrogram (onset.onset_strength_multi, feature defaults).
    onset_melspec_db = librosa.power_to_db(np.abs(librosa.feature.melspectrogram(
        y=percussive, sr=sr, n_fft=2048, hop_length=512, fmax=11025.0)))

    assembled = np.concatenate([mfcc, mfcc_delta, chroma_cqt, onset_env.reshape(1, -1),
                                beats_onehot.reshape(1, -1), tempogram], axis=0).T
    if not np.array_equal(assembled, features):
        raise SystemExit("the recorded intermediates do not assemble to the original features")

    assert len(log["tuning"]) == 1 and len(log["cqt"]) == 1
    tuning = log["tuning"][0][2]
    cqt_mag = np.abs(log["cqt"][0][2])
    calls = {}
    for args, kwargs, _ in log.get("resample", []):
        key = f"{kwargs.get('filter', 'kaiser_best')} {args[1]}->{args[2]}"
        calls[key] = calls.get(key, 0) + 1

    arrays = {
        "melspe_db": melspe_db, "mfcc": mfcc, "mfcc_delta": mfcc_delta,
        "harmonic": harmonic, "percussive": percussive, "chroma_cqt": chroma_cqt,
        "onset_env": onset_env, "tempogram": tempogram, "beats_onehot": beats_onehot,
        "features": features, "cqt_mag": cqt_mag, "onset_melspec_db": onset_melspec_db,
        "tempo_acf_mean": tempo_acf_mean,
    }
    facts = {}
    if n_octaves != 5:
        facts.update({"n_octaves": n_octaves, "cqt_n_bins": n_octaves * 36})
        facts["cqt_resample_calls"] = calls
    facts["tuning_bins36"] = float(tuning)
    facts["fmin_tuned_hz"] = float(librosa.note_to_hz("C1") * 2.0 ** (tuning / 36))
    facts["bpm"] = float(bpm)
    if "localscore" in log:
        assert len(log["localscore"]) == len(log["dp"]) == len(log["last_beat"]) == 1
        period = log["localscore"][0][0][1]
        localscore = log["localscore"][0][2]
        backlink, cumscore = log["dp"][0][2]
        facts["beat_period_frames"] = int(period)
        facts["last_beat_before_trim"] = int(log["last_beat"][0][2])
        arrays.update({"beat_localscore": np.asarray(localscore),
                       "beat_cumscore": np.asarray(cumscore),
                       "beat_backlink": np.asarray(backlink)})
    if not np.array_equal(np.flatnonzero(beats_onehot), beat_frames):
        raise SystemExit("beat_track's frames differ from the extractor's one-hot")
    facts["beat_frames"] = [int(b) for b in beat_frames]
    facts["onset_env_nonzero_frames"] = int(np.count_nonzero(onset_env))
    arrays["beat_frames"] = np.asarray(beat_frames, dtype=np.int64)
    arrays["audio"] = audio
    facts["sr"] = sr
    facts["N"] = int(len(audio))
    facts["T"] = int(features.shape[0])
    return arrays, facts


# --------------------------------------------------------------------------------------------
# Writing


def git_commit(path):
    try:
        return subprocess.run(["git", "-C", path, "rev-parse", "HEAD"], capture_output=True,
                              text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return None


def audio_sha256(audio):
    return hashlib.sha256(np.ascontiguousarray(audio, dtype="<f4").tobytes()).hexdigest()


def stored_form(name, array):
    """The compact layout's dtype for one array: float64 -> float32 when the tests' tolerance
    allows (and integers and beat scores unchanged)."""
    if array.dtype == np.float64 and name in TEST_TOLERANCE:
        as32 = array.astype(np.float32)
        err = float(np.max(np.abs(as32.astype(np.float64) - array))) if array.size else 0.0
        if err <= TEST_TOLERANCE[name] / 10:
            return as32, err
        raise SystemExit(f"{name}: float32 rounding {err:g} exceeds a tenth of its tolerance")
    return array, 0.0


def write_profile(out_dir, arrays, meta, layout, intermediates, audio_npy):
    os.makedirs(out_dir, exist_ok=True)
    shapes = {k: [list(v.shape), str(v.dtype)] for k, v in arrays.items()}
    meta = dict(meta)
    meta["shapes"] = shapes
    meta["audio_sha256"] = audio_sha256(arrays["audio"])
    stored, rounding = {}, {}
    for name, array in arrays.items():
        if layout == "compact":
            if name in FEATURE_SLICES:
                continue
            if name in INTERMEDIATES and not intermediates:
                continue
            if name == "audio" and not audio_npy:
                continue
            array, err = stored_form(name, array)
            if err:
                rounding[name] = err
        stored[name] = array
    for name in os.listdir(out_dir):
        if name.endswith(".npy") and name[:-4] not in stored:
            os.remove(os.path.join(out_dir, name))
    for name, array in stored.items():
        np.save(os.path.join(out_dir, name + ".npy"), array)
    if layout == "compact":
        meta["arrays"] = sorted(stored)
        meta["stored_dtypes"] = {k: str(v.dtype) for k, v in sorted(stored.items())}
        meta["feature_slices"] = {k: list(v) for k, v in FEATURE_SLICES.items()}
        if rounding:
            meta["float32_rounding_max_abs"] = rounding
    with open(os.path.join(out_dir, "meta.json"), "w") as f:
        json.dump(meta, f, indent=1)
        f.write("\n")
    return stored


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--librosa-src", required=True, help="checkout of librosa's git tag 0.8.1")
    p.add_argument("--bailando-src", required=True, help="checkout of lisiyao21/Bailando")
    p.add_argument("--resampy-src", help="checkout of bmcfee/resampy tag 0.2.2 (its kaiser_fast.npz); "
                   "without it the table is rebuilt from resampy 0.2.2's published parameters")
    p.add_argument("--audio", required=True, help="input audio file (WAV, FLAC, ...)")
    p.add_argument("--out", required=True, help="writes OUT/features/<clip>/ and OUT/features60/<clip>/")
    p.add_argument("--clip", help="clip name (default: the audio file's stem)")
    p.add_argument("--profiles", default="7.5,60", help="comma list of 7.5 and/or 60")
    p.add_argument("--layout", choices=["compact", "fixture"], default="compact")
    p.add_argument("--intermediates", default="7.5,60",
                   help="compact layout: profiles that keep melspe_db, harmonic, percussive, cqt_mag "
                        "and onset_melspec_db (comma list, or 'none')")
    p.add_argument("--audio-npy", default="7.5",
                   help="compact layout: profiles that store audio.npy (the others keep only "
                        "meta.json's audio_sha256); comma list, or 'none'")
    args = p.parse_args()

    clip = args.clip or os.path.splitext(os.path.basename(args.audio))[0]
    profiles = [s for s in args.profiles.split(",") if s]
    for s in profiles:
        if s not in PROFILES:
            p.error(f"unknown profile {s}")
    librosa, resampy = import_librosa(args.librosa_src, resampy_022_kaiser_fast(args.resampy_src))
    import numba
    import scipy

    versions = {"librosa": librosa.__version__, "numpy": np.__version__, "scipy": scipy.__version__,
                "numba": numba.__version__, "resampy_installed": resampy.__version__}
    for profile in profiles:
        folder, sr, script, _ = PROFILES[profile]
        audio, info = mono_loader(args.audio, sr)
        arrays, facts = run_profile(librosa, resampy, args.bailando_src, profile, audio)
        meta = {}
        for key in ("n_octaves", "cqt_n_bins", "cqt_resample_calls", "tuning_bins36", "fmin_tuned_hz",
                    "bpm", "beat_period_frames", "last_beat_before_trim", "beat_frames",
                    "onset_env_nonzero_frames"):
            if key in facts:
                meta[key] = facts[key]
        meta.update(info)
        meta["input"] = os.path.basename(args.audio)
        meta.update({"sr": facts["sr"], "N": facts["N"], "T": facts["T"]})
        meta["cqt_resampler"] = ("resampy 0.2.2 kaiser_fast (" +
                                 ("its kaiser_fast.npz" if args.resampy_src else "rebuilt") + ")")
        meta["versions"] = versions
        meta["sources"] = {"bailando_commit": git_commit(args.bailando_src),
                           "bailando_script": script,
                           "librosa_commit": git_commit(args.librosa_src)}
        if args.resampy_src:
            meta["sources"]["resampy_commit"] = git_commit(args.resampy_src)
        out_dir = os.path.join(args.out, folder, clip)
        stored = write_profile(out_dir, arrays, meta, args.layout,
                               profile in args.intermediates.split(","),
                               profile in args.audio_npy.split(","))
        print(f"{out_dir}: N={facts['N']} T={facts['T']} tuning={facts['tuning_bins36']:.2f} "
              f"bpm={facts['bpm']} beats={len(facts['beat_frames'])} "
              f"onset_nonzero={facts['onset_env_nonzero_frames']} arrays={len(stored)}")


if __name__ == "__main__":
    main()
