#!/usr/bin/python3
"""Converts original Bailando checkpoints (vqvae.pt + gpt.pt + the YAML config) into a project
model directory: config.json + weights.safetensors (format: docs/model-format.md).

Usage (Debian's interpreter, which has python3-torch and python3-yaml):
  /usr/bin/python3 tools/convert_bailando_checkpoint.py --vqvae vqvae.pt --gpt gpt.pt \
      --config config.yaml --out DIR [--name NAME] [--start-codes 423,12] [--dtype f32|f16|bf16]

The checkpoints are what the original code writes: torch.save({'model': DataParallel state_dict,
'config': EasyDict, 'epoch': int}). Keys lose their `module.` prefix; the attention `mask`
buffers are dropped (they are tril(ones(block, block)), which the loader rebuilds; the converter
checks that they are). Exit code 0 ok, 1 failure, 2 bad arguments or bad input.
"""

import argparse
import json
import os
import sys
import tempfile
import types

FORMAT_NAME = "bailando-model"
FORMAT_VERSION = 1
DTYPES = {  # --dtype -> (safetensors dtype, bytes per element)
    "f32": ("F32", 4),
    "f16": ("F16", 2),
    "bf16": ("BF16", 2),
}


class InputError(Exception):
    """Bad arguments or bad input files (exit code 2)."""


def install_easydict_shim():
    """The checkpoints pickle an easydict.EasyDict; Debian has no easydict package, and this
    torch ignores a custom pickle_module, so provide a module with that name instead."""
    try:
        import easydict  # noqa: F401
        return
    except ImportError:
        pass

    class EasyDict(dict):
        def __getattr__(self, key):
            try:
                return self[key]
            except KeyError as e:
                raise AttributeError(key) from e

    module = types.ModuleType("easydict")
    module.EasyDict = EasyDict
    sys.modules["easydict"] = module


def load_state_dict(path, torch):
    if not os.path.isfile(path):
        raise InputError(f"{path}: no such file")
    try:
        checkpoint = torch.load(path, map_location="cpu")
    except Exception as e:  # torch raises many types for corrupt files
        raise InputError(f"{path}: cannot be read as a torch checkpoint ({type(e).__name__}: {e})")
    if isinstance(checkpoint, dict) and "model" in checkpoint and isinstance(checkpoint["model"], dict):
        state = checkpoint["model"]
        epoch = checkpoint.get("epoch")
    elif isinstance(checkpoint, dict):
        state, epoch = checkpoint, None
    else:
        raise InputError(f"{path}: expected a dict with a 'model' state_dict, got {type(checkpoint).__name__}")
    out = {}
    for key, value in state.items():
        if not isinstance(key, str) or not torch.is_tensor(value):
            raise InputError(f"{path}: entry {key!r} is not a named tensor")
        name = key[len("module."):] if key.startswith("module.") else key
        if name in out:
            raise InputError(f"{path}: key {name!r} appears twice (with and without 'module.')")
        out[name] = value
    return out, epoch


def parse_start_codes(text):
    parts = text.split(",")
    if len(parts) != 2:
        raise InputError(f"--start-codes must be UP,DOWN (got {text!r})")
    try:
        return int(parts[0]), int(parts[1])
    except ValueError:
        raise InputError(f"--start-codes must be two integers (got {text!r})")


def tensor_bytes(tensor, dtype, torch):
    t = tensor.detach().to("cpu").contiguous()
    if not t.is_floating_point():
        raise InputError(f"tensor of dtype {t.dtype} cannot be stored as a weight")
    t = t.to({"F32": torch.float32, "F16": torch.float16, "BF16": torch.bfloat16}[dtype])
    if not torch.isfinite(t.float()).all():
        raise InputError("tensor has NaN/Inf values (or overflows the storage dtype)")
    if dtype == "BF16":
        t = t.view(torch.int16)  # numpy has no bfloat16; the bytes are what matters
    data = t.numpy()
    if sys.byteorder != "little":
        data = data.byteswap()
    return data.tobytes()


def write_safetensors(path, tensors, dtype_name, metadata, torch):
    st_dtype, elem_size = DTYPES[dtype_name]
    header = {"__metadata__": metadata}
    blobs = []
    offset = 0
    for name in sorted(tensors):
        try:
            blob = tensor_bytes(tensors[name], st_dtype, torch)
        except InputError as e:
            raise InputError(f"{name}: {e}")
        header[name] = {"dtype": st_dtype, "shape": list(tensors[name].shape),
                        "data_offsets": [offset, offset + len(blob)]}
        blobs.append(blob)
        offset += len(blob)
    header_bytes = json.dumps(header, separators=(",", ":")).encode("utf-8")
    # Pad with spaces so the data starts 8-byte aligned: the loader maps the file and uses the
    # tensors in place when they are aligned.
    header_bytes += b" " * ((8 - len(header_bytes) % 8) % 8)
    with open(path, "wb") as f:
        f.write(len(header_bytes).to_bytes(8, "little"))
        f.write(header_bytes)
        for blob in blobs:
            f.write(blob)


def build_config(yaml_config, name, start_codes):
    for key in ("structure", "structure_generate"):
        if not isinstance(yaml_config.get(key), dict):
            raise InputError(f"config: '{key}' is missing or not a mapping")
    structure = yaml_config["structure"]
    up_bins = structure.get("up_half", {}).get("l_bins")
    down_bins = structure.get("down_half", {}).get("l_bins")
    up, down = start_codes
    if not isinstance(up_bins, int) or not isinstance(down_bins, int):
        raise InputError("config: structure.up_half.l_bins / down_half.l_bins are missing")
    if not (0 <= up < up_bins and 0 <= down < down_bins):
        raise InputError(f"start codes {up},{down} are outside the codebooks ({up_bins}, {down_bins}); "
                         "pass --start-codes UP,DOWN")
    return {
        "format": FORMAT_NAME,
        "format_version": FORMAT_VERSION,
        "name": name,
        "default_start_codes": {"up": up, "down": down},
        "structure": structure,
        "structure_generate": yaml_config["structure_generate"],
    }


def check_and_drop_masks(gpt_state, block_size, torch):
    """The attention masks are constants the loader rebuilds; refuse checkpoints whose masks are
    not the causal tril(ones) the model code assumes."""
    expected = torch.tril(torch.ones(block_size, block_size)).view(1, 1, block_size, block_size)
    kept = {}
    for name, value in gpt_state.items():
        if name.endswith(".attn.mask"):
            if tuple(value.shape) != tuple(expected.shape) or not torch.equal(value.float(), expected):
                raise InputError(f"gpt: {name} is not tril(ones({block_size}, {block_size}))")
            continue
        kept[name] = value
    return kept


def convert(args):
    import yaml

    for path in (args.config, args.vqvae, args.gpt):
        if not os.path.isfile(path):
            raise InputError(f"{path}: no such file")
    with open(args.config, "rb") as f:
        try:
            yaml_config = yaml.safe_load(f.read().decode("utf-8"))
        except (yaml.YAMLError, UnicodeDecodeError) as e:
            raise InputError(f"{args.config}: not a YAML config ({e})")
    if not isinstance(yaml_config, dict):
        raise InputError(f"{args.config}: the top level must be a mapping")
    name = args.name or yaml_config.get("expname") or "bailando"
    config = build_config(yaml_config, str(name), parse_start_codes(args.start_codes))
    block_size = config["structure_generate"].get("block_size")
    if not isinstance(block_size, int) or block_size < 2:
        raise InputError("config: structure_generate.block_size must be an integer >= 2")

    import torch  # slow to import: only once the cheap checks passed

    install_easydict_shim()
    vqvae_state, vqvae_epoch = load_state_dict(args.vqvae, torch)
    gpt_state, gpt_epoch = load_state_dict(args.gpt, torch)
    for key in vqvae_state:
        if not key.startswith(("vqvae_up.", "vqvae_down.")):
            raise InputError(f"{args.vqvae}: unexpected key {key!r} (not a SepVQVAER checkpoint?)")
    for key in gpt_state:
        if not key.startswith(("gpt_base.", "gpt_head.", "critic_net.")):
            raise InputError(f"{args.gpt}: unexpected key {key!r} (not a CrossCondGPT2 checkpoint?)")
    gpt_state = check_and_drop_masks(gpt_state, block_size, torch)
    tensors = dict(vqvae_state)
    tensors.update(gpt_state)

    metadata = {"format": FORMAT_NAME, "converted_from": f"{os.path.basename(args.vqvae)} + "
                f"{os.path.basename(args.gpt)}", "vqvae_epoch": str(vqvae_epoch), "gpt_epoch": str(gpt_epoch)}
    os.makedirs(args.out, exist_ok=True)
    # Write into temporaries and rename, so an interrupted run never leaves a half-written model.
    fd, weights_tmp = tempfile.mkstemp(prefix=".weights.", dir=args.out)
    os.close(fd)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(weights_tmp, 0o666 & ~umask)  # mkstemp creates 0600; the model is not a secret
    try:
        write_safetensors(weights_tmp, tensors, args.dtype, metadata, torch)
        config_tmp = os.path.join(args.out, ".config.json.tmp")
        with open(config_tmp, "w") as f:
            json.dump(config, f, indent=2)
            f.write("\n")
        os.replace(weights_tmp, os.path.join(args.out, "weights.safetensors"))
        os.replace(config_tmp, os.path.join(args.out, "config.json"))
    finally:
        if os.path.exists(weights_tmp):
            os.unlink(weights_tmp)
    print(f"wrote {args.out}: {len(tensors)} tensors ({args.dtype}), name {name!r}, start codes "
          f"{config['default_start_codes']['up']},{config['default_start_codes']['down']}")


def main(argv):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--vqvae", required=True, help="original SepVQVAER checkpoint (.pt)")
    parser.add_argument("--gpt", required=True, help="original CrossCondGPT2 / AC checkpoint (.pt)")
    parser.add_argument("--config", required=True, help="the Bailando YAML config of the GPT run")
    parser.add_argument("--out", required=True, help="model directory to write")
    parser.add_argument("--name", help="model name for config.json (default: the YAML expname)")
    parser.add_argument("--start-codes", default="423,12",
                        help="default start codes UP,DOWN (default 423,12, the original demo's)")
    parser.add_argument("--dtype", choices=sorted(DTYPES), default="f32", help="storage dtype")
    try:
        args = parser.parse_args(argv)
    except SystemExit as e:
        return 0 if e.code == 0 else 2
    try:
        convert(args)
    except InputError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except OSError as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
