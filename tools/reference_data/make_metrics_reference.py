#!/usr/bin/python3
"""Reference outputs of Bailando's dance metrics (FID_k, FID_g, Div_k, Div_g, BAS) -> tests/data/metrics.

Runs the original evaluation code of a checkout of lisiyao21/Bailando, imported unmodified:
  utils/metrics_new.py        calc_and_save_feats (preprocessing + features), quantized_metrics
                              (normalisation, calc_fid, calculate_avg_distance)
  utils/features/kinetic.py   extract_kinetic_features (72-d, AIST++ kinetic features)
  utils/features/manual_new.py extract_manual_features (32-d geometric features, "manual")
  utils/beat_align_score.py   calc_db, BA (the Beat Align Score of one dance)
on joint clips cut from a synthetic SMPL corpus (`bailando synth-corpus`) and perturbations of them.
The only shim: `matplotlib` / `matplotlib.pyplot` are empty modules when matplotlib is missing
(beat_align_score.py imports pyplot at module level and never uses it in calc_db / BA).

Writes into --out (default tests/data/metrics):
  clips/<name>.npy        float32 (T, 24, 3): joint inputs (world metres, 60 fps, y up, SMPL order)
  clip_kinetic.npy        float32 (C, 72): the original's kinetic features of clips/, in the
                          order of meta.json "clips" (calc_and_save_feats: first 1200 frames,
                          positions relative to the first frame's root)
  clip_geometric.npy      float32 (C, 32): the same for extract_manual_features
  set_{generated,reference}_{kinetic,geometric}.npy  float32 (100, 72|32): the features that
                          calc_and_save_feats saves for two sets of 100 clips of 1200 frames (the
                          joints are not stored): reference = two windows of each of 50 corpus
                          clips, some tilted toward lying, some with the hips shifted, some with
                          jitter; generated = other windows of the same clips slowed, mirrored with
                          jitter, damped or partly frozen, some also tilted or hip-shifted
  expected.json           "sets": quantized_metrics on the sets (full; the first 20 generated rows;
                          geometric columns zeroed in both sets; zeroed in the reference only) and
                          on the two small clip folders of the CLI test ("cli"); "bas": the BAS of
                          each clip against the seeded beat frames listed there
  meta.json               provenance, clip and row names, "arrays"

Usage (from the repository root, Debian 12's numpy 1.24 / scipy 1.10):
  build/bin/bailando synth-corpus --clips 50 --heldout 0 --seed 11 --min-seconds 24 \
      --max-seconds 36 --audio-format flac16 --no-features --out CORPUS
  /usr/bin/python3 tools/reference_data/make_metrics_reference.py --bailando-src CHECKOUT \
      --corpus CORPUS --out tests/data/metrics
"""

import argparse
import contextlib
import io
import json
import multiprocessing
import os
import shutil
import subprocess
import sys
import tempfile
import types

import numpy as np

SET_SIZE = 100  # clips per set: more than the 72 kinetic dimensions, so both covariances are full rank
SUBSET_SIZE = 20  # the paper's regime: fewer generated clips than dimensions (singular covariance)
WINDOW = 1200  # frames the original keeps (calc_and_save_feats: [:1200])

# SMPL left/right joint pairs (mirroring swaps them and negates x).
MIRROR_PAIRS = [(1, 2), (4, 5), (7, 8), (10, 11), (13, 14), (16, 17), (18, 19), (20, 21), (22, 23)]

ORIGINAL = {}


def import_original(bailando_src):
    utils_dir = os.path.join(os.path.abspath(bailando_src), "utils")
    if not os.path.isfile(os.path.join(utils_dir, "metrics_new.py")):
        sys.exit(f"{utils_dir}/metrics_new.py not found: is --bailando-src a Bailando checkout?")
    try:
        import matplotlib.pyplot  # noqa: F401
    except ImportError:
        mpl = types.ModuleType("matplotlib")
        mpl.pyplot = types.ModuleType("matplotlib.pyplot")
        sys.modules["matplotlib"] = mpl
        sys.modules["matplotlib.pyplot"] = mpl.pyplot
    sys.path.insert(0, utils_dir)
    import metrics_new
    import beat_align_score
    from features.kinetic import extract_kinetic_features
    from features.manual_new import extract_manual_features

    for module in (metrics_new, beat_align_score):
        if not os.path.abspath(module.__file__).startswith(utils_dir):
            sys.exit(f"imported {module.__name__} from {module.__file__}, not from --bailando-src")
    ORIGINAL.update(
        metrics_new=metrics_new,
        beat_align_score=beat_align_score,
        extract_kinetic_features=extract_kinetic_features,
        extract_manual_features=extract_manual_features,
    )


def git_commit(path):
    try:
        return subprocess.run(["git", "-C", path, "rev-parse", "HEAD"], capture_output=True,
                              text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown (not a git checkout)"


# ---------------------------------------------------------------------------------------------
# Motion: corpus windows and perturbations (all float32 (T, 24, 3), metres).


def load_corpus(corpus):
    with open(os.path.join(corpus, "index.json")) as f:
        index = json.load(f)
    clips = []
    for clip in sorted(index["clips"], key=lambda c: c["id"]):
        dance = np.load(os.path.join(corpus, clip["id"], "dance.npy"))
        assert dance.dtype == np.float32 and dance.shape[1:] == (24, 3), dance.shape
        clips.append((clip["id"], dance))
    return index, clips


def time_stretch(x, factor, frames):
    """Plays x at `factor` times its speed (factor < 1: slower) for `frames` frames, by linear
    interpolation between its frames."""
    src = np.arange(frames) * factor
    i0 = np.minimum(np.floor(src).astype(np.int64), len(x) - 2)
    w = (src - i0)[:, None, None]
    return ((1 - w) * x[i0] + w * x[i0 + 1]).astype(np.float32)


def mirror(x):
    y = x.copy()
    for a, b in MIRROR_PAIRS:
        y[:, [a, b]] = x[:, [b, a]]
    y[:, :, 0] *= -1
    return y


def yaw(x, degrees):
    c, s = np.cos(np.radians(degrees)), np.sin(np.radians(degrees))
    r = np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    return (x.astype(np.float64) @ r.T).astype(np.float32)


def damp(x, amount, width=61):
    """Blends every joint toward its moving average over `width` frames: smaller, slower motion."""
    pad = width // 2
    padded = np.concatenate([np.repeat(x[:1], pad, 0), x, np.repeat(x[-1:], pad, 0)])
    kernel = np.ones(width) / width
    smooth = np.apply_along_axis(lambda v: np.convolve(v, kernel, mode="valid"), 0, padded)
    return ((1 - amount) * x + amount * smooth).astype(np.float32)


def freeze(x, start, stop):
    y = x.copy()
    y[start:stop] = x[start]
    return y


def smooth_bump(frames, start, length, ramp):
    """(frames,) weights: 0, a smoothstep up over `ramp` frames from `start`, 1, down again."""
    t = np.arange(frames, dtype=np.float64)
    up = np.clip((t - start) / ramp, 0, 1)
    down = np.clip((start + length - t) / ramp, 0, 1)
    w = np.minimum(up, down)
    return w * w * (3 - 2 * w)


def tilt(x, rng):
    """Leans the whole body forward about the x axis through the root, up to 60-88 degrees, for
    2-5 s (lying-down poses: the trunk near horizontal, the wrists near the lowest joint)."""
    t = len(x)
    length = int(rng.integers(120, 301))
    start = int(rng.integers(0, t - length))
    angle = np.radians(rng.uniform(60, 88)) * smooth_bump(t, start, length, 40)
    c, s = np.cos(angle), np.sin(angle)
    root = x[:, :1, :].astype(np.float64)
    p = x.astype(np.float64) - root
    y = p.copy()
    y[:, :, 1] = c[:, None] * p[:, :, 1] - s[:, None] * p[:, :, 2]
    y[:, :, 2] = s[:, None] * p[:, :, 1] + c[:, None] * p[:, :, 2]
    return (y + root).astype(np.float32)


def hip_shift(x, rng):
    """Moves the pelvis, hips and spine1 by 0.12-0.25 m forward or back for 1-4 s, with ramps of
    0.2-0.6 s (the root off the ankle-neck plane; the lower spine stretching fast)."""
    t = len(x)
    length = int(rng.integers(60, 241))
    start = int(rng.integers(0, t - length))
    ramp = int(rng.integers(12, 37))
    offset = rng.choice([-1, 1]) * rng.uniform(0.12, 0.25)
    y = x.copy()
    y[:, [0, 1, 2, 3], 2] += (offset * smooth_bump(t, start, length, ramp))[:, None]
    return y.astype(np.float32)


def variety(x, kind, rng):
    """Reference-set variety (kind 0..4): as is, tilted, hips shifted, 3 mm jitter, tilted and
    hips shifted. Together they make every geometric relation occur somewhere in the set."""
    if kind in (1, 4):
        x = tilt(x, rng)
    if kind in (2, 4):
        x = hip_shift(x, rng)
    if kind == 3:
        x = (x + rng.normal(0, 0.003, x.shape)).astype(np.float32)
    return x


def generated_variant(dance, kind, rng):
    """One 1200-frame 'generated' clip from a corpus dance (kind in 0..3)."""
    t = len(dance)
    start = int(rng.integers(0, t - WINDOW + 1))
    if kind == 0:  # slower (0.75x), as an under-energetic model
        src = dance[max(0, min(start, t - 902)):][:902]
        return time_stretch(src, 0.75, WINDOW)
    x = dance[start:start + WINDOW]
    if kind == 1:  # mirrored, turned, with 3 mm jitter
        y = yaw(mirror(x), float(rng.uniform(-60, 60)))
        return (y + rng.normal(0, 0.003, y.shape)).astype(np.float32)
    if kind == 2:  # damped toward a 1 s moving average, with a slow root drift
        y = damp(x, float(rng.uniform(0.3, 0.7)))
        drift = np.linspace(0, 1, WINDOW)[:, None] * rng.normal(0, 0.5, 3) * np.array([1, 0, 1])
        return (y + drift[:, None, :]).astype(np.float32)
    # partly frozen: a pose held for 4-8 s
    a = int(rng.integers(0, 500))
    return freeze(x, a, a + int(rng.integers(240, 481)))


def clip_inputs(clips, rng):
    """The stored joint clips: name -> (T, 24, 3) float32, and the two small CLI folders."""
    d = {cid: dance for cid, dance in clips}
    out = {}
    # World coordinates as the corpus writes them (root ~0.92 m high), longer than 1200 frames.
    out["corpus_1300"] = d["train_0000"][100:1400].copy()
    # Mirrored, turned, with 5 mm jitter (large accelerations).
    x = yaw(mirror(d["train_0001"][200:800]), 35.0)
    out["jitter_600"] = (x + rng.normal(0, 0.005, x.shape)).astype(np.float32)
    # Slowed to half speed, with a frozen second in the middle, shifted away from the origin.
    x = freeze(time_stretch(d["train_0002"][300:460], 0.5, 300), 120, 180)
    out["slow_frozen_300"] = (x + np.array([1.5, 0.0, -2.0], np.float32)).astype(np.float32)
    # The fewest frames the features allow (3).
    out["short_3"] = d["train_0003"][500:503].copy()
    # Degenerate frames: all joints on one point for 10 frames (zero vectors: NaN comparisons),
    # then a dance.
    x = d["train_0004"][0:40].copy()
    x[:10] = np.array([0.3, 0.9, 0.1], np.float32)
    out["degenerate_40"] = x
    # Three reference-like clips for the CLI test's reference folder.
    out["ref_400_a"] = d["train_0005"][0:400].copy()
    out["ref_400_b"] = d["train_0006"][600:1000].copy()
    out["ref_400_c"] = damp(d["train_0007"][300:700], 0.4)
    return out


# ---------------------------------------------------------------------------------------------
# The original code.


def _features_worker(args):
    """calc_and_save_feats on one folder of dict files; returns {name: (kinetic, manual)}."""
    bailando_src, root = args
    import_original(bailando_src)
    with contextlib.redirect_stdout(io.StringIO()):
        ORIGINAL["metrics_new"].calc_and_save_feats(root)
    out = {}
    for name in os.listdir(os.path.join(root, "kinetic_features")):
        out[name[:-4]] = (np.load(os.path.join(root, "kinetic_features", name)),
                          np.load(os.path.join(root, "manual_features_new", name)))
    return out


def write_pred_dicts(root, named_clips):
    """The files calc_and_save_feats reads: np.save of {'pred_position': (T, 72)} per clip."""
    os.makedirs(root, exist_ok=True)
    for name, joints in named_clips.items():
        np.save(os.path.join(root, name + ".npy"),
                {"pred_position": joints.reshape(len(joints), 72)}, allow_pickle=True)


def original_features(bailando_src, named_clips, jobs, tmp):
    """The original preprocessing + features of each clip, computed in `jobs` processes."""
    names = sorted(named_clips)
    chunks = [names[i::jobs] for i in range(jobs)]
    roots = []
    for i, chunk in enumerate(chunks):
        root = os.path.join(tmp, f"features_{len(os.listdir(tmp))}_{i}")
        write_pred_dicts(root, {n: named_clips[n] for n in chunk})
        roots.append(root)
    with multiprocessing.Pool(jobs) as pool:
        results = pool.map(_features_worker, [(bailando_src, r) for r in roots])
    merged = {}
    for r in results:
        merged.update(r)
    assert sorted(merged) == names
    return merged


def feature_folder(root, features):
    """A folder as quantized_metrics reads it: kinetic_features/ and manual_features_new/."""
    for sub in ("kinetic_features", "manual_features_new"):
        os.makedirs(os.path.join(root, sub), exist_ok=True)
    for name, (k, m) in features.items():
        np.save(os.path.join(root, "kinetic_features", name + ".npy"), k)
        np.save(os.path.join(root, "manual_features_new", name + ".npy"), m)


def quantized(tmp, generated, reference, label):
    """metrics_new.quantized_metrics(generated folder, reference folder), with this project's key
    names (the original's "_m" (manual) is "_g" here, "_gt" is "_reference"), and whether each
    calc_fid call printed its singular-product message (the eps fallback)."""
    g, r = os.path.join(tmp, label + "_generated"), os.path.join(tmp, label + "_reference")
    feature_folder(g, generated)
    feature_folder(r, reference)
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        metrics = ORIGINAL["metrics_new"].quantized_metrics(g, r)
    names = {"fid_k": "fid_k", "fid_m": "fid_g", "div_k": "div_k", "div_m": "div_g",
             "div_k_gt": "div_k_reference", "div_m_gt": "div_g_reference"}
    out = {}
    for key, value in metrics.items():
        if isinstance(value, (complex, np.complexfloating)):
            out[names[key] + "_imag"] = float(value.imag)  # the original returns a complex FID
        out[names[key]] = float(np.real(value))
    # calc_fid prints the two shapes, then the message when sqrtm was not finite.
    kind = None
    out["fid_k_eps_fallback"] = out["fid_g_eps_fallback"] = False
    for line in printed.getvalue().splitlines():
        if line.startswith("(") and line.endswith(", 72)"):
            kind = "k"
        elif line.startswith("(") and line.endswith(", 32)"):
            kind = "g"
        elif "singular product" in line:
            out[f"fid_{kind}_eps_fallback"] = True
    out["generated_clips"] = len(generated)
    out["reference_clips"] = len(reference)
    return out


def modified(features, columns):
    """Copies of (kinetic, geometric) pairs with the given geometric columns set to 0."""
    out = {}
    for name, (k, m) in features.items():
        m = m.copy()
        m[list(columns)] = 0
        out[name] = (k, m)
    return out


def beat_align(joints, rng):
    """The original's BA of one dance against seeded 'music' beats (60 fps frame indices): beats
    every 24-36 frames with a random phase, cut to the motion length as get_mb does."""
    bas = ORIGINAL["beat_align_score"]
    motion_beats, length = bas.calc_db(joints.reshape(len(joints), 72))
    period = int(rng.integers(24, 37))
    beats = np.arange(int(rng.integers(0, period)), len(joints) + period, period)
    beat60 = np.zeros(len(joints) + 8)
    beat60[beats[beats < len(beat60)]] = 1
    music_beats = np.arange(length)[beat60[:length].astype(bool)]
    if len(music_beats) == 0 or len(motion_beats[0]) == 0:
        return None
    return {"beat60_frames": [int(b) for b in np.nonzero(beat60)[0]],
            "beat60_length": int(len(beat60)),
            "music_beats": [int(b) for b in music_beats],
            "motion_beats": [int(b) for b in motion_beats[0]],
            "bas": float(bas.BA(music_beats, motion_beats))}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--bailando-src", required=True, help="checkout of lisiyao21/Bailando")
    ap.add_argument("--corpus", required=True,
                    help="a `bailando synth-corpus` folder (see the usage above)")
    ap.add_argument("--out", default="tests/data/metrics")
    ap.add_argument("--seed", type=int, default=20240613)
    ap.add_argument("--jobs", type=int, default=2, help="processes for the original features")
    ap.add_argument("--bailando-commit", default="",
                    help="the checkout's commit, recorded when --bailando-src is not a git "
                         "checkout (e.g. a `git archive` export)")
    args = ap.parse_args()
    import_original(args.bailando_src)

    index, clips = load_corpus(args.corpus)
    if len(clips) < SET_SIZE // 2:
        sys.exit(f"--corpus has {len(clips)} clips; {SET_SIZE // 2} are needed")
    rng = np.random.default_rng(args.seed)

    # The two sets: 'reference' = the corpus as it is (two windows a clip: the first and the last
    # 1200 frames), 'generated' = perturbed windows of the same clips (slowed, mirrored + jitter,
    # damped, partly frozen; kind cycles over the clips).
    reference, generated = {}, {}
    for i, (cid, dance) in enumerate(clips[:SET_SIZE // 2]):
        reference[f"{cid}_first"] = variety(dance[:WINDOW], (2 * i) % 5, rng)
        reference[f"{cid}_last"] = variety(dance[-WINDOW:], (2 * i + 1) % 5, rng)
        for v in range(2):
            x = generated_variant(dance, (2 * i + v) % 4, rng)
            generated[f"{cid}_v{v}"] = variety(x, [0, 1, 2][(i + v) % 3], rng)
    inputs = clip_inputs(clips, rng)

    tmp = tempfile.mkdtemp(prefix="metrics-reference-")
    try:
        feats_ref = original_features(args.bailando_src, reference, args.jobs, tmp)
        feats_gen = original_features(args.bailando_src, generated, args.jobs, tmp)
        feats_clip = original_features(args.bailando_src, inputs, args.jobs, tmp)

        # Each case: the generated rows used (the first N of set_generated_*), the geometric
        # columns set to 0 in both sets and in the reference set only (before normalisation).
        cases = {
            "full": (SET_SIZE, [], []),
            f"subset{SUBSET_SIZE}": (SUBSET_SIZE, [], []),
            # Exact zero rows and columns in both covariances (a relation that never occurs).
            "zero_columns": (SET_SIZE, [27, 28, 29, 30], []),
            # A relation the reference never shows but the generated set does: (x - 0) / 1e-10.
            "constant_reference_column": (SET_SIZE, [], [4, 5]),
        }
        gen_names = sorted(feats_gen)
        sets = {}
        for label, (rows, both, ref_only) in cases.items():
            g = modified({n: feats_gen[n] for n in gen_names[:rows]}, both)
            r = modified(modified(feats_ref, both), ref_only)
            sets[label] = quantized(tmp, g, r, label)
            sets[label].update(generated_rows=rows, zero_columns_both=both,
                               zero_columns_reference=ref_only)
        cli_gen = ["corpus_1300", "jitter_600", "slow_frozen_300"]
        cli_ref = ["ref_400_a", "ref_400_b", "ref_400_c"]
        sets["cli"] = quantized(tmp, {n: feats_clip[n] for n in cli_gen},
                                {n: feats_clip[n] for n in cli_ref}, "cli")
    finally:
        shutil.rmtree(tmp)

    out = args.out
    os.makedirs(os.path.join(out, "clips"), exist_ok=True)
    for stale in os.listdir(os.path.join(out, "clips")):
        os.remove(os.path.join(out, "clips", stale))
    arrays = []
    clip_names = sorted(inputs)
    for name in clip_names:
        np.save(os.path.join(out, "clips", name + ".npy"), inputs[name])
        arrays.append("clips/" + name)

    def save(name, array):
        np.save(os.path.join(out, name + ".npy"), array)
        arrays.append(name)

    save("clip_kinetic", np.stack([feats_clip[n][0] for n in clip_names]))
    save("clip_geometric", np.stack([feats_clip[n][1] for n in clip_names]))
    gen_names, ref_names = sorted(feats_gen), sorted(feats_ref)
    save("set_generated_kinetic", np.stack([feats_gen[n][0] for n in gen_names]))
    save("set_generated_geometric", np.stack([feats_gen[n][1] for n in gen_names]))
    save("set_reference_kinetic", np.stack([feats_ref[n][0] for n in ref_names]))
    save("set_reference_geometric", np.stack([feats_ref[n][1] for n in ref_names]))

    bas = {}
    for name in clip_names:
        result = beat_align(inputs[name], rng)
        if result is not None:
            bas[name] = result

    expected = {
        "sets": sets,
        "cli": {"generated": cli_gen, "reference": cli_ref},
        "bas": bas,
    }
    with open(os.path.join(out, "expected.json"), "w") as f:
        json.dump(expected, f, indent=1, sort_keys=True)
        f.write("\n")
    import scipy

    meta = {
        "generator": "tools/reference_data/make_metrics_reference.py",
        "bailando_commit": args.bailando_commit or git_commit(args.bailando_src),
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "seed": args.seed,
        "corpus": {"corpus_seed": index["corpus_seed"], "generator_version":
                   index["generator_version"], "clips": len(clips),
                   "min_seconds": index["min_seconds"], "max_seconds": index["max_seconds"]},
        "clips": clip_names,
        "clip_frames": {n: int(len(inputs[n])) for n in clip_names},
        "set_generated_rows": gen_names,
        "set_reference_rows": ref_names,
        "arrays": sorted(arrays),
    }
    with open(os.path.join(out, "meta.json"), "w") as f:
        json.dump(meta, f, indent=1, sort_keys=True)
        f.write("\n")
    print(json.dumps(expected["sets"], indent=1, sort_keys=True))


if __name__ == "__main__":
    main()
