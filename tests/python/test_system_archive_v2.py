"""A map file written by an earlier build (archive format version 2, commit c1255b3) still
loads, and the loaded system continues with the outputs that build gave, to rounding: the
local BA's analytic stereo Jacobian (since cfeb401) moves poses by about 1e-13 m at keyframes.

The fixture (``data/archive_v2_parked.*``) is a ``parked`` run (416 x 126, 12 frames, seed 0,
800 ORB features) saved before frame 8; the JSON holds that build's outputs of frames 8-11.
The sequence is rendered again here (the renderer is deterministic)."""

from __future__ import annotations

import json
import lzma
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from motslam.data import Sequence
from motslam.frontends import OracleFrontend
from motslam.sim import generate
from motslam.system import System

DATA = Path(__file__).parent / "data"


@pytest.fixture(scope="module")
def expected() -> dict[str, Any]:
    return json.loads((DATA / "archive_v2_parked.json").read_text())


def test_a_version_2_file_continues_as_its_build_did(
    expected: dict[str, Any], tmp_path_factory: pytest.TempPathFactory
) -> None:
    root = tmp_path_factory.mktemp("v2")
    archive = root / "parked_v2.motslam"
    archive.write_bytes(lzma.decompress((DATA / "archive_v2_parked.motslam.xz").read_bytes()))
    seq = Sequence(
        generate(
            expected["scenario"],
            root / "seq",
            frames=expected["frames"],
            seed=expected["seed"],
            width=expected["width"],
            height=expected["height"],
        )
    )
    system = System.load(archive)
    assert system.config.n_features == expected["config"]["n_features"]
    # Settings newer than the file keep the behaviour of its build: the local BA in Ceres with
    # its own tolerance, and world3d filters without the object states' feedback.
    assert system.config.ba_function_tolerance == 1e-6
    assert system.config.ba_use_ceres is True
    assert system.config.world3d_state_feedback is False
    frontend = OracleFrontend(seq)
    steps = expected["steps"]
    assert [s["frame"] for s in steps] == list(range(expected["saved_before_frame"], len(seq)))
    sources = set()
    for step in steps:
        out = system.step(frontend[step["frame"]])
        assert out.tracking_state == step["tracking_state"]
        np.testing.assert_allclose(
            out.T_wc, step["T_wc"], rtol=0, atol=1e-9, err_msg=f"frame {step['frame']}"
        )
        assert [o.track_id for o in out.objects] == [o["track_id"] for o in step["objects"]]
        for o, e in zip(out.objects, step["objects"], strict=True):
            assert o.pose_source == e["pose_source"]
            np.testing.assert_allclose(
                o.T_wo, e["T_wo"], rtol=0, atol=1e-9, err_msg=f"track {o.track_id}"
            )
            np.testing.assert_allclose(o.dims, e["dims"], rtol=0, atol=1e-9)
            sources.add(o.pose_source)
    # The saved state carried objects with points and BA-refined poses, not just detections.
    assert {"points", "optimized"} <= sources
    _, poses = system.trajectory()
    assert len(poses) == expected["num_poses"]
    np.testing.assert_allclose(poses[-1], expected["trajectory_last"], rtol=0, atol=1e-9)
