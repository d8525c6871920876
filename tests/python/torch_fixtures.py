"""Pytest fixtures shared by the tests that run the networks."""

from __future__ import annotations

from collections.abc import Iterator

import pytest


@pytest.fixture(autouse=True, scope="module")
def one_torch_thread() -> Iterator[None]:
    """One torch thread: on a busy 2-core machine, OpenMP's two threads wait on each other
    at every small operation (measured 10x slower than one thread). Import it into a test
    module to apply it there."""
    try:
        import torch
    except ImportError:
        yield
        return
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)
