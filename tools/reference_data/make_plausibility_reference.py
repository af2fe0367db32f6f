#!/usr/bin/python3
"""Reference numbers of the plausibility metrics -> tests/data/metrics/plausibility_expected.json.

Runs the reference code on the joint clips of tests/data/metrics/clips (and any --extra-clips):
  Lodge  (li-ronghui/LODGE)    metric/foot_skating.py  calc_foot_skating_ratio, per clip, and
                               its __main__'s set figure (mean left + mean right) / 2
  EDGE   (Stanford-TML/EDGE)   eval/eval_pfc.py        calc_physical_score (the PFC), per clip
                               (a folder of one .pkl) and on the CLI test's generated folder
Both files are imported unmodified from checkouts given on the command line (never from this
repository). Shims, all outside their code:
  - Lodge's calc_foot_skating_ratio takes SMPL-X parameters (T, 139) and runs its own forward
    kinematics (dld.data.render_joints.smplfk.do_smplxfk). Here that module is replaced by one
    whose do_smplxfk returns the clip's joints plus the parameters' translation channels
    data[:, 4:7], which are 0 on input: so set_on_ground_139's floor (it lowers data[:, 5] by
    frame 0's toe height) moves the joints exactly as it moves Lodge's FK output, and everything
    after the FK is Lodge's own code on this project's joints. `turtle` (imported and unused; it
    needs tkinter) is an empty module, and the module global `ground_height`, which Lodge's
    __main__ sets to 0, is set to 0.
  - EDGE reads {"full_pose": (S, 24, 3)} pickles, z up: the joints are turned from this project's
    y up to z up, (x, y, z) -> (x, -z, y) (a rotation: EDGE only uses "up" and "horizontal").
  - Both expect 30 fps motion (FineDance; EDGE's AIST++ at 30 fps, DT = 1/30): they get frames
    0, 2, 4, ... of the 60 fps clips, as the C++ (core/metrics/plausibility.h) reads them.
Not from the reference code (neither has them): ground penetration and bone-length variation are
this project's definitions; they are computed here in plain numpy, independently of the C++, so
that the test checks the C++ against a second implementation (docs/metrics.md says so).

Usage (from the repository root, Debian 12's /usr/bin/python3 with python3-numpy, python3-torch,
python3-tqdm):
  /usr/bin/python3 tools/reference_data/make_plausibility_reference.py \
      --lodge-src LODGE_CHECKOUT --edge-src EDGE_CHECKOUT [--out tests/data/metrics]
"""

import argparse
import contextlib
import glob
import importlib.util
import io
import json
import math
import os
import pickle
import re
import subprocess
import sys
import tempfile
import types

import numpy as np
import torch

FRAME_STEP = 2  # 60 fps -> 30 fps
CLI_GENERATED = ["corpus_1300", "jitter_600", "slow_frozen_300"]  # evaluate_motion_cli_test
# SMPL bones (parent, child) in child order: core/common/smpl_skeleton.h kSmplParents.
PARENTS = [-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19, 20, 21]
LEFT_TOE, RIGHT_TOE = 10, 11
TOE_TIE = np.float32(0.02)  # Lodge's set_on_ground_139


def git_commit(path, given):
    if given:
        return given
    try:
        return subprocess.run(["git", "-C", path, "rev-parse", "HEAD"], capture_output=True,
                              text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown (not a git checkout)"


def load_module(name, path):
    if not os.path.isfile(path):
        sys.exit(f"{path} not found")
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


# ---------------------------------------------------------------------------------------------
# Lodge


class JointsFk:
    """Stands in for Lodge's SMPL-X forward kinematics: the current clip's joints (S, 24, 3) plus
    the parameters' translation channels 4:7 (0 until set_on_ground_139 lowers channel 5)."""

    joints = None

    @classmethod
    def do_smplxfk(cls, data, smplx_model):
        return cls.joints + data[:, None, 4:7]


def import_lodge(src):
    fk = types.ModuleType("dld.data.render_joints.smplfk")
    fk.do_smplxfk = JointsFk.do_smplxfk
    fk.SMPLX_Skeleton = lambda *a, **k: None
    fk.ax_from_6v = fk.ax_to_6v = None
    for name in ("dld", "dld.data", "dld.data.render_joints"):
        sys.modules[name] = types.ModuleType(name)
    sys.modules["dld.data.render_joints.smplfk"] = fk
    try:
        import turtle  # noqa: F401
    except ImportError:
        sys.modules["turtle"] = types.ModuleType("turtle")
        sys.modules["turtle"].left = None
    module = load_module("lodge_foot_skating", os.path.join(src, "metric", "foot_skating.py"))
    module.ground_height = 0  # what Lodge's __main__ sets
    return module


def lodge_skating(lodge, joints30):
    JointsFk.joints = torch.from_numpy(joints30)
    data = np.zeros((len(joints30), 139), dtype=np.float32)
    with contextlib.redirect_stdout(io.StringIO()):
        left, right = lodge.calc_foot_skating_ratio(data)
    return left, right


# ---------------------------------------------------------------------------------------------
# EDGE


def edge_pfc(edge, clips30, tmp, label):
    """EDGE's calc_physical_score on a folder of these clips: its printed mean PFC."""
    folder = os.path.join(tmp, label)
    os.makedirs(folder)
    for name, joints30 in clips30.items():
        z_up = np.stack([joints30[..., 0], -joints30[..., 2], joints30[..., 1]], axis=-1)
        with open(os.path.join(folder, name + ".pkl"), "wb") as f:
            pickle.dump({"full_pose": z_up.astype(np.float32)}, f)
    out = io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(io.StringIO()):
        edge.calc_physical_score(folder)
    match = re.search(r"has a mean PFC of (\S+)", out.getvalue())
    if not match:
        sys.exit(f"EDGE printed no PFC for {label}: {out.getvalue()!r}")
    return float(match.group(1))


# ---------------------------------------------------------------------------------------------
# This project's own definitions (no reference code has them), in numpy


def lodge_floor(joints):
    """Lodge's set_on_ground_139 floor, float32: frame 0's toes."""
    left, right = joints[0, LEFT_TOE, 1], joints[0, RIGHT_TOE, 1]
    return (left + right) / np.float32(2) if abs(left - right) < TOE_TIE else min(left, right)


def penetration_mm(joints, floor):
    depth = (np.float64(floor) - joints[:, :, 1].astype(np.float64)) * 1000.0
    return max(0.0, float(depth.max()))


def bone_cv(joints):
    j = joints.astype(np.float64)
    lengths = np.linalg.norm(j[:, 1:] - j[:, PARENTS[1:]], axis=-1)  # (T, 23)
    mean = lengths.mean(axis=0)
    cv = lengths.std(axis=0) / mean
    return float(cv.mean()), float(cv.max())


def none_if_nan(x):
    return None if x is None or math.isnan(x) else float(x)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--lodge-src", required=True,
                    help="checkout of li-ronghui/LODGE (metric/foot_skating.py)")
    ap.add_argument("--edge-src", required=True, help="checkout of Stanford-TML/EDGE (eval/eval_pfc.py)")
    ap.add_argument("--lodge-commit", default="", help="recorded when --lodge-src is no git checkout")
    ap.add_argument("--edge-commit", default="", help="recorded when --edge-src is no git checkout")
    ap.add_argument("--out", default="tests/data/metrics",
                    help="folder with clips/*.npy; plausibility_expected.json is written there")
    args = ap.parse_args()
    lodge = import_lodge(args.lodge_src)
    edge = load_module("edge_eval_pfc", os.path.join(args.edge_src, "eval", "eval_pfc.py"))

    paths = sorted(glob.glob(os.path.join(args.out, "clips", "*.npy")))
    if not paths:
        sys.exit(f"no clips in {args.out}/clips")
    clips = {}
    for path in paths:
        joints = np.load(path)
        assert joints.dtype == np.float32 and joints.shape[1:] == (24, 3), (path, joints.shape)
        clips[os.path.basename(path)[:-4]] = joints

    expected = {}
    with tempfile.TemporaryDirectory(prefix="plausibility-reference-") as tmp:
        for name, joints in clips.items():
            joints30 = np.ascontiguousarray(joints[::FRAME_STEP])
            left, right = lodge_skating(lodge, joints30)
            floor = lodge_floor(joints)
            cv_mean, cv_max = bone_cv(joints)
            entry = {
                "frames": int(len(joints)),
                "frames_30fps": int(len(joints30)),
                "lodge_left_ratio": none_if_nan(left),
                "lodge_right_ratio": none_if_nan(right),
                "floor_height": float(floor),
                "ground_penetration_mm": penetration_mm(joints, floor),
                "bone_length_cv": cv_mean,
                "bone_length_cv_max": cv_max,
            }
            # EDGE needs S >= 3 frames (S - 2 accelerations; max() of none fails).
            if len(joints30) >= 3:
                entry["edge_pfc"] = edge_pfc(edge, {name: joints30}, tmp, name)
            expected[name] = entry
        # The sets of the CLI test: Lodge's __main__ figure and EDGE's folder mean.
        lefts = [expected[n]["lodge_left_ratio"] for n in CLI_GENERATED]
        rights = [expected[n]["lodge_right_ratio"] for n in CLI_GENERATED]
        cli = {
            "clips": CLI_GENERATED,
            "lodge_foot_skating_ratio": (float(np.mean(lefts)) + float(np.mean(rights))) / 2,
            "edge_pfc": edge_pfc(edge, {n: np.ascontiguousarray(clips[n][::FRAME_STEP])
                                        for n in CLI_GENERATED}, tmp, "cli"),
        }

    doc = {
        "generator": "tools/reference_data/make_plausibility_reference.py",
        "lodge_commit": git_commit(args.lodge_src, args.lodge_commit),
        "edge_commit": git_commit(args.edge_src, args.edge_commit),
        "numpy": np.__version__,
        "torch": torch.__version__,
        "frame_step": FRAME_STEP,
        "clips": expected,
        "cli": cli,
    }
    out = os.path.join(args.out, "plausibility_expected.json")
    with open(out, "w") as f:
        json.dump(doc, f, indent=1, sort_keys=True)
        f.write("\n")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
