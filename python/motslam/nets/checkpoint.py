"""Strict checkpoint loading shared by the networks: a missing or mismatching checkpoint is an
error that names the file and the first offending keys, never a silent random start."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path

import torch
from torch import nn

#: How many offending keys an error message lists.
_KEYS_SHOWN = 8


class CheckpointError(ValueError):
    """A checkpoint file that is missing, unreadable, or does not fit the network."""


def read_state_dict(path: str | Path) -> dict[str, torch.Tensor]:
    """The tensors of a checkpoint file (``.pth``/``.pt``), unwrapped from the usual containers.

    Accepts a bare state dict or one stored under ``"model"``, ``"state_dict"`` or
    ``"model_state_dict"`` (detectron2, Lightning and plain training scripts save those).
    ``DataParallel``'s ``"module."`` prefix is removed.
    """
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"{path}: checkpoint file not found")
    try:
        obj = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # torch raises many kinds for a damaged file
        raise CheckpointError(f"{path}: not a readable torch checkpoint ({exc})") from exc
    for wrapper in ("model", "state_dict", "model_state_dict"):
        if isinstance(obj, Mapping) and isinstance(obj.get(wrapper), Mapping):
            obj = obj[wrapper]
            break
    if not isinstance(obj, Mapping):
        raise CheckpointError(f"{path}: expected a state dict, found {type(obj).__name__}")
    tensors = {str(k): v for k, v in obj.items() if isinstance(v, torch.Tensor)}
    if tensors and all(k.startswith("module.") for k in tensors):
        tensors = {k[len("module.") :]: v for k, v in tensors.items()}
    return tensors


def _listed(keys: list[str]) -> str:
    shown = ", ".join(keys[:_KEYS_SHOWN])
    more = len(keys) - _KEYS_SHOWN
    return shown + (f" (and {more} more)" if more > 0 else "")


def check_state_dict(
    module: nn.Module,
    state: Mapping[str, torch.Tensor],
    source: str | Path,
    ignore: Callable[[str], bool] | None = None,
) -> None:
    """Raise :class:`CheckpointError` unless ``state`` fits ``module`` key for key and shape for
    shape. ``ignore(key)`` drops checkpoint keys the network has no use for (say, a training
    head)."""
    expected = module.state_dict()
    given = {k: v for k, v in state.items() if ignore is None or not ignore(k)}
    missing = [k for k in expected if k not in given]
    unexpected = [k for k in given if k not in expected]
    mismatched = [
        f"{k} {tuple(given[k].shape)} != {tuple(v.shape)}"
        for k, v in expected.items()
        if k in given and tuple(given[k].shape) != tuple(v.shape)
    ]
    problems = []
    if missing:
        problems.append(f"missing keys: {_listed(missing)}")
    if unexpected:
        problems.append(f"unexpected keys: {_listed(unexpected)}")
    if mismatched:
        problems.append(f"shape mismatches (checkpoint != network): {_listed(mismatched)}")
    if problems:
        raise CheckpointError(
            f"{source}: checkpoint does not fit {type(module).__name__}: " + "; ".join(problems)
        )


def load_checkpoint(
    module: nn.Module,
    path: str | Path,
    key_map: Callable[[str], str | None] | None = None,
    ignore: Callable[[str], bool] | None = None,
) -> None:
    """Load ``path`` into ``module`` with ``strict=True`` after checking every key and shape.

    ``key_map`` renames checkpoint keys to the network's (return ``None`` to drop a key), for
    checkpoints from another code base (detectron2's Mask R-CNN, say).
    """
    state = read_state_dict(path)
    if key_map is not None:
        renamed: dict[str, torch.Tensor] = {}
        for key, value in state.items():
            new_key = key_map(key)
            if new_key is not None:
                renamed[new_key] = value
        state = renamed
    check_state_dict(module, state, path, ignore)
    given = {k: v for k, v in state.items() if ignore is None or not ignore(k)}
    module.load_state_dict(given, strict=True)
