#!/usr/bin/python3
"""Prints `key<TAB>shape` for every state_dict entry of original Bailando checkpoints (without the
DataParallel `module.` prefix), for the key/shape parity test. Usage: list_checkpoint_keys.py A.pt ..."""
import sys
import types

import torch

try:
    import easydict  # noqa: F401
except ImportError:  # the checkpoints pickle an EasyDict config; a stand-in class is enough
    module = types.ModuleType("easydict")
    module.EasyDict = type("EasyDict", (dict,), {})
    sys.modules["easydict"] = module

for path in sys.argv[1:]:
    for key, value in torch.load(path, map_location="cpu")["model"].items():
        name = key[len("module."):] if key.startswith("module.") else key
        print(f"{name}\t{','.join(str(d) for d in value.shape)}")
