#!/usr/bin/env python3
"""The baseline for bench/model: times the ORIGINAL Bailando code (a checkout of
github.com/lisiyao21/Bailando, not part of this project) on the same full-size weights as the C++
benchmark, i.e. a model directory written by `bailando init-model`.

Only the harness is ours; the model code is imported from the checkout as is. Shims, applied here
and only here: Tensor.cuda() is the identity (CPU only), the checkout's `models/__init__.py` is
skipped (it imports training-only modules), tqdm is a no-op.

Usage (Debian's interpreter, which has python3-torch):
  /usr/bin/python3 bench/model/original_baseline.py --bailando-src CHECKOUT --model DIR \
      [--threads 1,2] [--steps 60]
Prints one JSON object per thread count: ms per GPT forward of the default sliding window with
28 codes of context (wall and process CPU), ms per step of the cyclic window (shift 15, averaged
over whole cycles), VQ-VAE decode ms per code.
"""
import argparse
import json
import os
import sys
import time
import types

import numpy as np
import torch


class Attr(dict):
    """The original reads its YAML config through attribute access (EasyDict)."""

    def __getattr__(self, key):
        try:
            return self[key]
        except KeyError:
            raise AttributeError(key)


def attr(x):
    if isinstance(x, dict):
        return Attr({k: attr(v) for k, v in x.items()})
    if isinstance(x, list):
        return [attr(v) for v in x]
    return x


def read_safetensors(path):
    """F32 safetensors without the safetensors package (not in Debian 12)."""
    raw = open(path, "rb").read()
    n = int.from_bytes(raw[:8], "little")
    header = json.loads(raw[8:8 + n])
    out = {}
    for name, entry in header.items():
        if name == "__metadata__":
            continue
        if entry["dtype"] != "F32":
            sys.exit(f"{path}: {name} is {entry['dtype']}; write the model with --storage f32")
        begin, end = entry["data_offsets"]
        data = np.frombuffer(raw, np.float32, (end - begin) // 4, 8 + n + begin)
        out[name] = torch.from_numpy(data.reshape(entry["shape"]).copy())
    return out


def import_original(src):
    models_dir = os.path.join(src, "models")
    if not os.path.isfile(os.path.join(models_dir, "cross_cond_gpt2.py")):
        sys.exit(f"{src}: not a Bailando checkout (no models/cross_cond_gpt2.py)")
    torch.Tensor.cuda = lambda self, *a, **k: self
    tqdm = types.ModuleType("tqdm")
    tqdm.tqdm = lambda x, *a, **k: x
    sys.modules["tqdm"] = tqdm
    package = types.ModuleType("models")
    package.__path__ = [models_dir]
    sys.modules["models"] = package
    from models.cross_cond_gpt2 import CrossCondGPT2
    from models.sep_vqvae_root import SepVQVAER
    return CrossCondGPT2, SepVQVAER


def run(model_dir, threads, steps, CrossCondGPT2, SepVQVAER):
    torch.set_num_threads(threads)
    cfg = attr(json.load(open(os.path.join(model_dir, "config.json"))))
    weights = read_safetensors(os.path.join(model_dir, "weights.safetensors"))
    gpt = CrossCondGPT2(cfg.structure_generate).eval()
    vqvae = SepVQVAER(cfg.structure).eval()
    block = cfg.structure_generate.block_size
    # The causal masks are buffers of the original modules; project model files do not store them.
    masks = {f"{part}.blocks.{i}.attn.mask": torch.tril(torch.ones(block, block)).view(1, 1, block, block)
             for part, layers in (("gpt_base", cfg.structure_generate.base.n_layer),
                                  ("gpt_head", cfg.structure_generate.head.n_layer))
             for i in range(layers)}
    gpt.load_state_dict({**{k: v for k, v in weights.items() if k.startswith("gpt_")}, **masks}, strict=True)
    vqvae.load_state_dict({k: v for k, v in weights.items() if k.startswith("vqvae_")}, strict=True)

    # Time every forward the original sampler makes (its glue around them is negligible).
    wall, cpu = [], []
    forward = gpt.forward

    def timed_forward(*a, **k):
        t0, c0 = time.perf_counter(), time.process_time()
        r = forward(*a, **k)
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
        return r

    gpt.forward = timed_forward
    torch.manual_seed(0)
    music = torch.randn(1, steps, 438)
    start = (torch.tensor([[423]]), torch.tensor([[12]]))
    out = {"threads": threads, "steps": steps}
    with torch.no_grad():
        for shift in (None, 15):
            wall.clear()
            cpu.clear()
            t0 = time.perf_counter()
            codes = gpt.sample(start, music, shift=shift)
            out[f"sample_total_s_shift_{shift or 0}"] = time.perf_counter() - t0
            context = block - 1  # forwards from here on see a full window of 28 codes
            late = wall[context:]
            if shift is None:
                out["default_window_ms_per_step"] = 1e3 * sum(late) / len(late)
                out["default_window_cpu_ms_per_step"] = 1e3 * sum(cpu[context:]) / len(late)
            else:
                period = context - shift + 1
                cycles = len(late) // period * period
                out["shift15_ms_per_step"] = 1e3 * sum(late[1:1 + cycles]) / cycles
                out["shift15_cpu_ms_per_step"] = 1e3 * sum(cpu[context + 1:context + 1 + cycles]) / cycles
        reps = 3
        t0 = time.perf_counter()
        for _ in range(reps):
            vqvae.decode((codes[0], codes[1]))
        out["vqvae_decode_ms_per_code"] = 1e3 * (time.perf_counter() - t0) / reps / codes[0][0].size(1)
    return out


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--bailando-src", required=True, help="checkout of lisiyao21/Bailando")
    parser.add_argument("--model", required=True, help="model directory (bailando init-model, F32)")
    parser.add_argument("--threads", default="1,2", help="comma-separated intra-op thread counts")
    parser.add_argument("--steps", type=int, default=60, help="music frames = GPT steps per sample")
    args = parser.parse_args()
    if args.steps < 60:
        sys.exit("--steps must be >= 60 (28 warm-up steps, then whole shift cycles)")
    classes = import_original(args.bailando_src)
    for threads in (int(t) for t in args.threads.split(",")):
        print(json.dumps(run(args.model, threads, args.steps, *classes)), flush=True)


if __name__ == "__main__":
    main()
