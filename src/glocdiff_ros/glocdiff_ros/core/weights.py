"""Weights as safetensors (never pickles), with the model's config as JSON metadata."""
from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import torch
from safetensors.torch import load_file, save_file

from glocdiff_ros.core.errors import GlocDiffError


def save_module(module: torch.nn.Module, path, config=None, extra: dict | None = None):
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    meta = {"config": json.dumps(dataclasses.asdict(config) if dataclasses.is_dataclass(config) else (config or {}))}
    for k, v in (extra or {}).items():
        meta[k] = json.dumps(v)
    tensors = {k: v.detach().cpu().contiguous() for k, v in module.state_dict().items()}
    tmp = path.with_suffix(".tmp")
    save_file(tensors, str(tmp), metadata=meta)
    tmp.rename(path)


def read_metadata(path) -> dict:
    from safetensors import safe_open

    path = Path(path)
    if not path.is_file():
        raise GlocDiffError(f"{path}: weights file not found")
    try:
        with safe_open(str(path), framework="pt") as f:
            meta = f.metadata() or {}
    except Exception as e:  # noqa: BLE001 - a truncated or foreign file
        raise GlocDiffError(f"{path}: not a readable safetensors file ({e})") from None
    return {k: json.loads(v) for k, v in meta.items()}


def load_module(module: torch.nn.Module, path):
    path = Path(path)
    try:
        state = load_file(str(path))
    except Exception as e:  # noqa: BLE001
        raise GlocDiffError(f"{path}: not a readable safetensors file ({e})") from None
    own = module.state_dict()
    missing = [k for k in own if k not in state]
    unexpected = [k for k in state if k not in own]
    if missing or unexpected:
        raise GlocDiffError(f"{path}: weights do not match the model ({len(missing)} tensors missing, e.g. "
                            f"{missing[:3]}; {len(unexpected)} unexpected, e.g. {unexpected[:3]})")
    wrong = [(k, tuple(v.shape), tuple(own[k].shape)) for k, v in state.items() if v.shape != own[k].shape]
    if wrong:
        k, got, want = wrong[0]
        raise GlocDiffError(f"{path}: {len(wrong)} tensors have the wrong shape, e.g. {k} is {got}, the model "
                            f"needs {want} (weights of another model configuration?)")
    module.load_state_dict(state, strict=True)
    return module
