"""Strict checkpoint loading: missing / corrupt files, wrappers, prefixes and key mismatches."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

torch = pytest.importorskip("torch")

from torch import nn  # noqa: E402

from motslam.nets.checkpoint import (  # noqa: E402
    CheckpointError,
    check_state_dict,
    load_checkpoint,
    read_state_dict,
)


class Tiny(nn.Module):
    def __init__(self) -> None:
        super().__init__()
        self.conv = nn.Conv2d(3, 4, 3)
        self.bn = nn.BatchNorm2d(4)
        self.head = nn.Linear(4, 2)


def _state(seed: int = 0) -> dict[str, Any]:
    torch.manual_seed(seed)
    return {k: v.clone() for k, v in Tiny().state_dict().items()}


def test_missing_file_is_named(tmp_path: Path) -> None:
    path = tmp_path / "nothing.pth"
    with pytest.raises(CheckpointError, match="nothing.pth: checkpoint file not found"):
        read_state_dict(path)
    with pytest.raises(ValueError):  # a CheckpointError is a ValueError
        load_checkpoint(Tiny(), path)


@pytest.mark.filterwarnings("ignore:Detected pickle protocol")
def test_corrupt_and_non_dict_files(tmp_path: Path) -> None:
    bad = tmp_path / "bad.pth"
    bad.write_bytes(b"\x80\x04 not a torch file")
    with pytest.raises(CheckpointError, match=r"bad\.pth: not a readable torch checkpoint"):
        read_state_dict(bad)
    truncated = tmp_path / "truncated.pth"
    torch.save(_state(), truncated)
    truncated.write_bytes(truncated.read_bytes()[:200])
    with pytest.raises(CheckpointError, match="truncated.pth: not a readable"):
        read_state_dict(truncated)
    listed = tmp_path / "list.pth"
    torch.save([torch.zeros(1)], listed)
    with pytest.raises(CheckpointError, match="list.pth: expected a state dict, found list"):
        read_state_dict(listed)


@pytest.mark.parametrize("wrapper", ["model", "state_dict", "model_state_dict"])
def test_wrapped_dicts_and_module_prefix(tmp_path: Path, wrapper: str) -> None:
    state = _state(1)
    path = tmp_path / "wrapped.pth"
    torch.save({wrapper: {f"module.{k}": v for k, v in state.items()}, "epoch": 3}, path)
    read = read_state_dict(path)
    assert set(read) == set(state)
    net = Tiny()
    load_checkpoint(net, path)
    for key, value in state.items():
        assert torch.equal(net.state_dict()[key], value), key


def test_module_prefix_only_stripped_when_every_key_has_it(tmp_path: Path) -> None:
    path = tmp_path / "mixed.pth"
    torch.save({"module.a": torch.zeros(1), "b": torch.zeros(1)}, path)
    assert set(read_state_dict(path)) == {"module.a", "b"}


def test_missing_unexpected_and_mismatched_keys_are_named(tmp_path: Path) -> None:
    state = _state()
    del state["bn.running_var"]
    state["extra.weight"] = torch.zeros(2)
    state["head.weight"] = torch.zeros(3, 4)
    path = tmp_path / "partial.pth"
    torch.save(state, path)
    before = {k: v.clone() for k, v in Tiny().state_dict().items()}
    net = Tiny()
    net.load_state_dict(before)
    with pytest.raises(CheckpointError) as err:
        load_checkpoint(net, path)
    message = str(err.value)
    assert message.startswith(f"{path}: checkpoint does not fit Tiny")
    assert "missing keys: bn.running_var" in message
    assert "unexpected keys: extra.weight" in message
    assert "head.weight (3, 4) != (2, 4)" in message
    for key, value in before.items():  # nothing was loaded
        assert torch.equal(net.state_dict()[key], value), key


def test_long_key_lists_are_cut(tmp_path: Path) -> None:
    state = {f"unused{k}": torch.zeros(1) for k in range(12)}
    state.update(_state())
    with pytest.raises(
        CheckpointError, match=r"unexpected keys: unused0, .*unused7 \(and 4 more\)"
    ):
        check_state_dict(Tiny(), state, "somewhere.pth")


def test_key_map_and_ignore(tmp_path: Path) -> None:
    state = _state(2)
    path = tmp_path / "renamed.pth"
    saved = {k.replace("head.", "classifier."): v for k, v in state.items()}
    saved["aux.weight"] = torch.zeros(5)
    saved["drop.me"] = torch.zeros(1)
    torch.save(saved, path)
    net = Tiny()

    def rename(key: str) -> str | None:
        if key == "drop.me":
            return None
        return key.replace("classifier.", "head.")

    with pytest.raises(CheckpointError, match="unexpected keys: aux.weight"):
        load_checkpoint(net, path, key_map=rename)
    load_checkpoint(net, path, key_map=rename, ignore=lambda k: k.startswith("aux."))
    assert torch.equal(net.head.weight, state["head.weight"])
