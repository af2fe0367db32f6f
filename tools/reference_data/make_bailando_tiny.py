#!/usr/bin/python3
"""Reference outputs of the original Bailando model code for a tiny configuration (bailando-tiny).

Builds the original SepVQVAER and CrossCondGPT2 (`models/` of a checkout of lisiyao21/Bailando)
from a Bailando YAML config, on CPU, and either loads existing checkpoints (--vqvae/--gpt) or
draws seeded random weights and saves checkpoints the way the original trainers do
(`torch.save({'model': nn.DataParallel(model).state_dict(), 'config': config, 'epoch': 1})`).
Then it runs the original code on them and writes, into --out:

  config.yaml, vqvae.pt, gpt.pt             the model
  music.npy [S, 438] f32                    sampler conditioning (first music frame already dropped)
  first_codes.npy [2] i64                   start codes (up, down)
  greedy_codes_{up,down}.npy [S+1] i64      CrossCondGPT2.sample (greedy), default window
  greedy_pose_raw.npy [8(S+1), 72] f32      SepVQVAER.decode of those codes (root = velocity)
  greedy_pose.npy                           root velocity integrated (as mc_gpt_all.py's eval)
  greedy_joints.npy                         world positions (as utils/functional.py visualizeAndWrite)
  greedy_shift15_*                          the same with sample(..., shift=15)
  window_{up,down}.npy [28] i64             one forward pass on these codes and music[0:28]:
  window_logits_{up,down}.npy [28, 64] f32  its logits
  encode_input.npy [512, 72] f32 -> encode_codes_{up,down}.npy [64] i64   SepVQVAER.encode
  meta.json                                 provenance and "arrays" (the .npy files written)

The inputs (music, start codes, window codes, encode input) are read from --inputs DIR when given
(e.g. an existing bailando-tiny folder), else drawn from --input-seed.

The only adaptation of the original code is `torch.Tensor.cuda` made the identity (the original
calls `.cuda()` inside SepVQVAER.decode and the bottleneck; this torch is CPU-only).

Needs Debian 12's /usr/bin/python3 with python3-torch python3-numpy python3-yaml python3-easydict
python3-tqdm python3-scipy (the original `models` package imports tqdm and scipy).
"""

import argparse
import json
import math
import os
import shutil
import subprocess
import sys

import numpy as np

INPUT_FILES = ["music", "first_codes", "window_up", "window_down", "encode_input"]


def import_bailando(bailando_src):
    import torch

    torch.Tensor.cuda = lambda self, *args, **kwargs: self  # CPU-only torch
    sys.path.insert(0, os.path.abspath(bailando_src))
    import models  # the original package

    if not os.path.abspath(models.__file__).startswith(os.path.abspath(bailando_src)):
        sys.exit(f"imported models from {models.__file__}, not from --bailando-src")
    return torch, models


def load_config(path):
    import yaml
    from easydict import EasyDict

    with open(path) as f:
        return EasyDict(yaml.safe_load(f))


def seeded_weights(module, seed, torch):
    """The fixture's random weights: one torch stream from `seed`, drawn over named_parameters()
    in order and then over the codebook buffers (`...bottleneck.level_blocks.N.k`):
      tok_emb_* / pos_emb: randn * 0.5;   codebooks k: randn;
      cond_emb.weight: 1 + 0.1 randn;     LayerNorm weights (1-D weights): 1 + 0.1 randn;
      biases: 0.05 randn;                 other weights: randn / sqrt(fan_in),
    fan_in = product of the weight's shape after dim 0. Attention masks keep their tril(ones)."""
    torch.manual_seed(seed)
    with torch.no_grad():
        for name, p in module.named_parameters():
            r = torch.randn(p.shape)
            leaf = name.split(".")[-1]
            if name.endswith("pos_emb") or ".tok_emb_" in name:
                p.copy_(r * 0.5)
            elif name.endswith("cond_emb.weight") or (leaf == "weight" and p.dim() == 1):
                p.copy_(1.0 + 0.1 * r)
            elif leaf == "bias":
                p.copy_(0.05 * r)
            else:
                p.copy_(r / math.sqrt(p[0].numel()))
        for name, b in module.named_buffers():
            if name.split(".")[-1] == "k":
                b.copy_(torch.randn(b.shape))


def draw_inputs(seed, steps, vocab_up, vocab_down, torch):
    """Inputs when no --inputs folder is given (not the recipe of the original fixture's inputs,
    which is not recorded; the project's data keeps its inputs and passes them with --inputs)."""
    g = torch.Generator().manual_seed(seed)
    return {
        "music": torch.randn(steps, 438, generator=g).numpy(),
        "first_codes": np.array([torch.randint(vocab_up, (1,), generator=g).item(),
                                 torch.randint(vocab_down, (1,), generator=g).item()], np.int64),
        "window_up": torch.randint(vocab_up, (28,), generator=g).numpy().astype(np.int64),
        "window_down": torch.randint(vocab_down, (28,), generator=g).numpy().astype(np.int64),
        "encode_input": torch.randn(512, 72, generator=g).numpy(),
    }


def integrate_root(pose, torch):
    """mc_gpt_all.py eval (config.global_vel): channels 0..2 are the root's per-frame velocity;
    p[0] = 0, p[i] = p[i-1] + v[i-1]. pose: (1, T, 72) float32 tensor, returns a new tensor."""
    pose = pose.clone()
    global_vel = pose[:, :, :3].clone()
    pose[:, 0, :3] = 0
    for i in range(1, pose.size(1)):
        pose[:, i, :3] = pose[:, i - 1, :3] + global_vel[:, i - 1, :]
    return pose


def world_joints(pose):
    """utils/functional.py visualizeAndWrite (rotmat False): every joint plus the root position,
    channels 0..2 keep the root. pose: (T, 72) float32 numpy."""
    root = pose[:, :3]
    out = pose + np.tile(root, (1, 24))
    out[:, :3] = root
    return out


def git_commit(path):
    try:
        return subprocess.run(["git", "-C", path, "rev-parse", "HEAD"], capture_output=True,
                              text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return None


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--bailando-src", required=True, help="checkout of lisiyao21/Bailando")
    p.add_argument("--config", required=True, help="Bailando YAML config (structure, structure_generate)")
    p.add_argument("--out", required=True)
    p.add_argument("--vqvae", help="existing VQ-VAE checkpoint (else seeded weights, saved to OUT/vqvae.pt)")
    p.add_argument("--gpt", help="existing GPT checkpoint (else seeded weights, saved to OUT/gpt.pt)")
    p.add_argument("--weight-seed", type=int, default=8,
                   help="torch seed of the random weights (8 reproduces the fixture checkpoints)")
    p.add_argument("--inputs", help="folder with music.npy, first_codes.npy, window_up.npy, "
                                    "window_down.npy, encode_input.npy")
    p.add_argument("--input-seed", type=int, default=7, help="seed of the inputs without --inputs")
    p.add_argument("--steps", type=int, default=64, help="music frames handed to the sampler (without --inputs)")
    p.add_argument("--shift", type=int, default=15, help="the second sampler run's shift")
    p.add_argument("--threads", type=int, default=2,
                   help="torch intra-op threads; the fixture outputs were made with 2 (other counts "
                        "change float outputs by float32 rounding, never the codes)")
    args = p.parse_args()

    torch, models = import_bailando(args.bailando_src)
    torch.set_num_threads(args.threads)
    config = load_config(args.config)
    os.makedirs(args.out, exist_ok=True)

    # The models, as mc_gpt_all.py's _build_model makes them (DataParallel around each).
    vqvae = torch.nn.DataParallel(getattr(models, config.structure.name)(config.structure))
    gpt = torch.nn.DataParallel(getattr(models, config.structure_generate.name)(config.structure_generate))
    sources = {}
    for tag, model, path in (("vqvae", vqvae, args.vqvae), ("gpt", gpt, args.gpt)):
        out_path = os.path.join(args.out, f"{tag}.pt")
        if path:
            checkpoint = torch.load(path, map_location="cpu")
            model.load_state_dict(checkpoint["model"])
            if os.path.abspath(path) != os.path.abspath(out_path):
                shutil.copyfile(path, out_path)
            sources[tag] = "loaded"
        else:
            seeded_weights(model.module, args.weight_seed, torch)
            torch.save({"model": model.state_dict(), "config": config, "epoch": 1}, out_path)
            sources[tag] = f"seeded random weights (torch seed {args.weight_seed})"
    if os.path.abspath(args.config) != os.path.abspath(os.path.join(args.out, "config.yaml")):
        shutil.copyfile(args.config, os.path.join(args.out, "config.yaml"))
    vqvae.eval()
    gpt.eval()

    base = config.structure_generate.base
    if args.inputs:
        inputs = {n: np.load(os.path.join(args.inputs, n + ".npy")) for n in INPUT_FILES}
    else:
        inputs = draw_inputs(args.input_seed, args.steps, base.vocab_size_up, base.vocab_size_down, torch)
    out = dict(inputs)

    with torch.no_grad():
        cond = torch.from_numpy(inputs["music"]).float()[None]  # (1, S, 438)
        first = inputs["first_codes"]
        for prefix, shift in (("greedy", None), (f"greedy_shift{args.shift}", args.shift)):
            x = (torch.full((1, 1), int(first[0]), dtype=torch.long),
                 torch.full((1, 1), int(first[1]), dtype=torch.long))
            zs = gpt.module.sample(x, cond=cond, shift=shift)  # ([up (1, S+1)], [down (1, S+1)])
            pose_raw = vqvae.module.decode(zs)  # (1, 8(S+1), 72)
            pose = integrate_root(pose_raw, torch)
            out[f"{prefix}_codes_up"] = zs[0][0][0].numpy().astype(np.int64)
            out[f"{prefix}_codes_down"] = zs[1][0][0].numpy().astype(np.int64)
            out[f"{prefix}_pose_raw"] = pose_raw[0].numpy()
            out[f"{prefix}_pose"] = pose[0].numpy()
            out[f"{prefix}_joints"] = world_joints(pose[0].numpy().copy())

        t = len(inputs["window_up"])
        (logits_up, logits_down), _ = gpt.module(
            (torch.from_numpy(inputs["window_up"])[None], torch.from_numpy(inputs["window_down"])[None]),
            cond[:, :t])
        out["window_logits_up"] = logits_up[0].numpy()
        out["window_logits_down"] = logits_down[0].numpy()

        zup, zdown = vqvae.module.encode(torch.from_numpy(inputs["encode_input"]).float()[None])
        out["encode_codes_up"] = zup[0][0].numpy().astype(np.int64)
        out["encode_codes_down"] = zdown[0][0].numpy().astype(np.int64)

    for name, array in out.items():
        np.save(os.path.join(args.out, name + ".npy"), array)
    meta = {
        "bailando_commit": git_commit(args.bailando_src),
        "torch": torch.__version__,
        "torch_threads": args.threads,
        "weights": sources,
        "inputs": "from --inputs" if args.inputs else f"drawn (seed {args.input_seed})",
        "sampler": {"greedy": "CrossCondGPT2.sample(shift=None)",
                    f"greedy_shift{args.shift}": f"CrossCondGPT2.sample(shift={args.shift})"},
        "shapes": {n: [list(a.shape), str(a.dtype)] for n, a in sorted(out.items())},
        "arrays": sorted(out),
    }
    with open(os.path.join(args.out, "meta.json"), "w") as f:
        json.dump(meta, f, indent=1)
        f.write("\n")
    print(f"{args.out}: {len(out)} arrays; codes up {out['greedy_codes_up'][:8]} ...")


if __name__ == "__main__":
    main()
