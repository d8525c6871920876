"""Determinism across thread counts: the engine's OpenCV with 1 and 2 threads (and none) gives
bit-identical trajectories, maps and object tracks (motslam mode, oracle inputs)."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import numpy.typing as npt
import pytest

from motslam import _core
from motslam.data import Sequence
from motslam.frontends import OracleFrontend
from motslam.sim import generate
from motslam.system import System


@pytest.fixture(scope="module")
def seq(tmp_path_factory: pytest.TempPathFactory) -> Sequence:
    root = tmp_path_factory.mktemp("urban")
    return Sequence(generate("urban", root, frames=14, seed=0, width=640, height=192))


@pytest.fixture()
def restore_threads() -> Iterator[None]:
    before = _core.get_num_threads()
    yield
    _core.set_num_threads(before)


def _run(seq: Sequence, threads: int) -> tuple[list[npt.NDArray[np.float64]], list[tuple]]:
    _core.set_num_threads(threads)
    system = System(_core.Config(camera=seq.camera, mode="motslam"))
    frontend = OracleFrontend(seq)
    objects = []
    for i in range(len(seq)):
        out = system.step(frontend[i])
        objects.append(tuple((o.track_id, o.label, o.score, *o.box) for o in out.objects))
    times, poses = system.trajectory()
    return [times, poses, system.map_points()], objects


@pytest.mark.usefixtures("restore_threads")
def test_results_do_not_depend_on_the_thread_count(seq: Sequence) -> None:
    one, objects_one = _run(seq, 1)
    for threads in (2, 0):
        other, objects_other = _run(seq, threads)
        assert objects_other == objects_one
        for a, b in zip(one, other, strict=True):
            assert a.shape == b.shape and np.array_equal(a, b), threads
    assert len(one[0]) == len(seq) and any(objects_one)
