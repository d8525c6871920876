"""Fuzzing the C++ geometry: Lie groups, the pinhole camera, KITTI 3D boxes.

Property: a clean result or ValueError / TypeError, never a crash or another exception. A
clean result of a constructor is a valid element (finite matrix, rotation block a rotation);
functions on arrays return the documented shape.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from hypothesis import given
from hypothesis import strategies as st
from test_fuzz_arrays import (
    FLOAT_DTYPES,
    FUZZ,
    arrays,
    finite_or_special,
    fuzz_summary,  # noqa: F401  (the case count)
    mostly,
    outcome,
    scalars,
)

from motslam import _core

GROUPS: dict[str, tuple[type[Any], int, int]] = {
    # name -> (class, matrix size, tangent size)
    "SO3": (_core.SO3, 3, 3),
    "SE3": (_core.SE3, 4, 6),
    "Sim3": (_core.Sim3, 4, 7),
}


def _rotation(seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    q, r = np.linalg.qr(rng.standard_normal((3, 3)))
    q *= np.sign(np.diag(r))
    if np.linalg.det(q) < 0:
        q[:, 0] *= -1
    return q


def _assert_valid(g: Any, size: int) -> None:
    M = np.asarray(g.matrix())
    assert M.shape == (size, size)
    assert np.all(np.isfinite(M)), f"a non-finite {type(g).__name__} was made: {M}"
    R = np.asarray(g.rotation()) if hasattr(g, "rotation") else M
    assert np.abs(R @ R.T - np.eye(3)).max() < 1e-6


@FUZZ
@given(
    name=st.sampled_from(sorted(GROUPS)),
    T=arrays((4, 4), FLOAT_DTYPES),
    near=st.booleans(),
    seed=st.integers(0, 1000),
    tol=st.one_of(st.just(1e-5), finite_or_special()),
)
def test_from_matrix(name: str, T: Any, near: bool, seed: int, tol: float) -> None:
    cls, size, _ = GROUPS[name]
    if near:  # a valid matrix, perturbed in one entry (exercises the tolerance check)
        T = np.eye(size)
        T[:3, :3] = _rotation(seed)
        T.flat[seed % T.size] += [0.0, 1e-7, 1e-3, np.nan, 1e300][seed % 5]
    g = outcome(f"{name}.from_matrix", lambda: cls.from_matrix(T, tol))
    if g is not None:
        _assert_valid(g, size)


@FUZZ
@given(name=st.sampled_from(sorted(GROUPS)), data=st.data(), pts=arrays((-1, 3)))
def test_exp_log_act(name: str, data: st.DataObject, pts: Any) -> None:
    cls, size, dof = GROUPS[name]
    xi = data.draw(arrays((dof,), FLOAT_DTYPES))
    g = outcome(f"{name}.exp", lambda: cls.exp(xi))
    if g is None:
        return
    _assert_valid(g, size)  # non-finite input is refused, so an accepted one is finite
    log = np.asarray(g.log())
    assert log.shape == (dof,)
    out = outcome(f"{name}.act", lambda: g.act(pts))
    if out is not None:
        assert np.asarray(out).shape == np.asarray(pts).shape


@FUZZ
@given(
    name=st.sampled_from(sorted(GROUPS)),
    R=arrays((3, 3), FLOAT_DTYPES),
    t=arrays((3,), FLOAT_DTYPES),
    scale=mostly(2.0, scalars()),
    use_rotation=st.booleans(),
    seed=st.integers(0, 1000),
)
def test_constructors(name: str, R: Any, t: Any, scale: Any, use_rotation: bool, seed: int) -> None:
    cls, size, _ = GROUPS[name]
    if use_rotation:
        R = _rotation(seed)
    if name == "SO3":
        g = outcome("SO3.from_matrix(R)", lambda: cls.from_matrix(R))
    elif name == "SE3":
        g = outcome("SE3(R, t)", lambda: cls(R, t))
    else:
        g = outcome("Sim3(R, t, s)", lambda: cls(R, t, scale))
    if g is not None:
        _assert_valid(g, size)
        if name == "Sim3":
            assert np.isfinite(g.scale()) and g.scale() > 0


@FUZZ
@given(
    name=st.sampled_from(sorted(GROUPS)),
    data=st.data(),
    s=mostly(0.3, scalars()),
    state=st.one_of(arrays((4, 4)), st.tuples(arrays((4, 4))), st.just(())),
)
def test_interpolate_and_unpickle(name: str, data: st.DataObject, s: Any, state: Any) -> None:
    cls, size, dof = GROUPS[name]
    xa = data.draw(arrays((dof,), FLOAT_DTYPES, layouts=("c",)))
    xb = data.draw(arrays((dof,), FLOAT_DTYPES, layouts=("c",)))
    a = outcome(f"{name}.exp", lambda: cls.exp(xa))
    b = outcome(f"{name}.exp", lambda: cls.exp(xb))
    if a is not None and b is not None:
        g = outcome(f"{name}.interpolate", lambda: cls.interpolate(a, b, s))
        if g is not None:
            _assert_valid(g, size)
        outcome(f"{name}.__mul__", lambda: a * b)
        outcome(f"{name}.inverse", lambda: a.inverse())
    # Unpickling: a state is accepted only when it is a valid element, else ValueError. (A
    # blank object whose __setstate__ failed is never used: pybind11 leaves it uninitialised.)
    blank: Any = cls.__new__(cls)  # type: ignore[call-overload]
    if outcome(f"{name}.__setstate__", lambda: blank.__setstate__(state) or True):
        _assert_valid(blank, size)


@FUZZ
@given(
    fx=mostly(50.0, scalars()),
    fy=mostly(40.0, scalars()),
    cx=mostly(16.0, scalars()),
    cy=mostly(12.0, scalars()),
    width=mostly(32, scalars()),
    height=mostly(24, scalars()),
    K=arrays((3, 3), FLOAT_DTYPES),
)
def test_camera_constructors(
    fx: Any, fy: Any, cx: Any, cy: Any, width: Any, height: Any, K: Any
) -> None:
    cam = outcome("PinholeCamera(...)", lambda: _core.PinholeCamera(fx, fy, cx, cy, width, height))
    if cam is not None:
        assert cam.fx > 0 and cam.fy > 0 and cam.width > 0 and cam.height > 0
        assert np.all(np.isfinite(np.asarray(cam.K())))
    cam = outcome("PinholeCamera.from_K", lambda: _core.PinholeCamera.from_K(K, width, height))
    if cam is not None:
        assert cam.width > 0 and cam.height > 0 and np.all(np.isfinite(np.asarray(cam.K())))


CAMERA = _core.PinholeCamera(50.0, 50.0, 16.0, 12.0, 32, 24)


@FUZZ
@given(
    points=arrays((-1, 3)),
    uv=arrays((-1, 2)),
    depth=arrays((-1,)),
    border=mostly(0.0, scalars()),
)
def test_camera_methods(points: Any, uv: Any, depth: Any, border: Any) -> None:
    out = outcome("PinholeCamera.project", lambda: CAMERA.project(points))
    if out is not None:
        assert np.asarray(out).shape == (np.asarray(points).shape[0], 2)
    outcome("PinholeCamera.project_jacobian", lambda: CAMERA.project_jacobian(points))
    out = outcome("PinholeCamera.unproject", lambda: CAMERA.unproject(uv, depth))
    if out is not None:
        assert np.asarray(out).shape == (np.asarray(uv).shape[0], 3)
    out = outcome("PinholeCamera.in_image", lambda: CAMERA.in_image(uv, border))
    if out is not None:
        assert np.asarray(out).dtype == np.bool_


@FUZZ
@given(
    boxes=arrays((-1, 7), FLOAT_DTYPES),
    T_co=arrays((-1, 4, 4), FLOAT_DTYPES),
    dims=arrays((-1, 3), FLOAT_DTYPES),
    near_z=mostly(0.1, scalars()),
    valid_poses=st.booleans(),
)
def test_box3d_functions(boxes: Any, T_co: Any, dims: Any, near_z: Any, valid_poses: bool) -> None:
    corners = outcome("box3d_corners", lambda: _core.box3d_corners(boxes))
    if corners is not None:
        assert np.asarray(corners).shape == (np.asarray(boxes).shape[0], 8, 3)
    poses = outcome("box3d_to_pose", lambda: _core.box3d_to_pose(boxes))
    if poses is not None and valid_poses:
        T_co, dims = poses
    outcome("pose_to_box3d", lambda: _core.pose_to_box3d(T_co, dims))
    out = outcome("project_box3d", lambda: _core.project_box3d(boxes, CAMERA, near_z))
    if out is not None:
        out = np.asarray(out)
        assert out.shape == (np.asarray(boxes).shape[0], 4)
        ok = np.isfinite(out).all(axis=1)
        # the documented clip to [0, width] x [0, height]
        assert np.all(out[ok][:, [0, 2]] >= 0) and np.all(out[ok][:, [0, 2]] <= CAMERA.width)
        assert np.all(out[ok][:, [1, 3]] >= 0) and np.all(out[ok][:, [1, 3]] <= CAMERA.height)
