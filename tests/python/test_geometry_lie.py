"""SO3 / SE3 / Sim3 bindings against independent scipy computations."""

from __future__ import annotations

import copy
import pickle
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from scipy.linalg import expm, logm
from scipy.spatial.transform import Rotation

from motslam.geometry import SE3, SO3, Sim3

RNG = np.random.default_rng(5)
ANGLES = [0.0, 1e-10, 1e-6, 1e-4, 0.5, 2.0, np.pi - 1e-6]


def hat3(w: np.ndarray) -> np.ndarray:
    return np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])


def hat_se3(xi: np.ndarray) -> np.ndarray:
    A = np.zeros((4, 4))
    A[:3, :3] = hat3(xi[3:6])
    A[:3, 3] = xi[:3]
    return A


def hat_sim3(xi: np.ndarray) -> np.ndarray:
    A = hat_se3(xi[:6])
    A[:3, :3] += xi[6] * np.eye(3)
    return A


def rotvec(angle: float) -> np.ndarray:
    axis = RNG.normal(size=3)
    return angle * axis / np.linalg.norm(axis)


@pytest.mark.parametrize("angle", ANGLES)
def test_so3_matches_scipy(angle: float) -> None:
    w = rotvec(angle)
    R = SO3.exp(w)
    ref = Rotation.from_rotvec(w)
    np.testing.assert_allclose(R.matrix(), ref.as_matrix(), atol=1e-14)
    np.testing.assert_allclose(R.log(), w, atol=1e-12)
    q, q_ref = R.quaternion(), ref.as_quat()
    np.testing.assert_allclose(q * np.sign(q @ q_ref), q_ref, atol=1e-14)
    # log from a matrix built by scipy (the from_matrix path), angle close to pi included.
    np.testing.assert_allclose(SO3.from_matrix(ref.as_matrix()).log(), w, atol=1e-9)


@pytest.mark.parametrize("angle", ANGLES)
def test_se3_exp_log_match_matrix_exponential(angle: float) -> None:
    xi = np.concatenate([RNG.normal(size=3), rotvec(angle)])
    T = SE3.exp(xi)
    np.testing.assert_allclose(T.matrix(), expm(hat_se3(xi)), atol=1e-12)
    np.testing.assert_allclose(T.log(), xi, atol=1e-9)


@pytest.mark.parametrize("angle", ANGLES)
@pytest.mark.parametrize("sigma", [0.0, 1e-9, -0.4, 1.2])
def test_sim3_exp_log_match_matrix_exponential(angle: float, sigma: float) -> None:
    xi = np.concatenate([RNG.normal(size=3), rotvec(angle), [sigma]])
    S = Sim3.exp(xi)
    np.testing.assert_allclose(S.matrix(), expm(hat_sim3(xi)), atol=1e-12)
    np.testing.assert_allclose(S.log(), xi, atol=1e-9)
    assert S.scale() == pytest.approx(np.exp(sigma), rel=1e-14)


def random_se3() -> SE3:
    return SE3(
        Rotation.random(random_state=int(RNG.integers(1 << 30))).as_matrix(), RNG.normal(size=3)
    )


def test_se3_construction_accessors_and_algebra() -> None:
    R = Rotation.from_euler("zyx", [0.3, -0.2, 1.1]).as_matrix()
    t = np.array([1.0, -2.0, 0.5])
    T = SE3(R, t)
    np.testing.assert_allclose(T.rotation(), R, atol=1e-15)
    np.testing.assert_array_equal(T.translation(), t)
    M = np.eye(4)
    M[:3, :3], M[:3, 3] = R, t
    np.testing.assert_allclose(T.matrix(), M, atol=1e-15)
    np.testing.assert_allclose(SE3.from_matrix(M).matrix(), M, atol=1e-15)
    np.testing.assert_allclose(T.inverse().matrix(), np.linalg.inv(M), atol=1e-14)
    U = random_se3()
    np.testing.assert_allclose((T * U).matrix(), M @ U.matrix(), atol=1e-14)
    p = RNG.normal(size=(5, 3))
    np.testing.assert_allclose(T.act(p), p @ R.T + t, atol=1e-14)
    np.testing.assert_allclose(SE3().matrix(), np.eye(4))


def test_sim3_construction_and_from_matrix() -> None:
    R = Rotation.from_rotvec([0.2, 0.1, -0.4]).as_matrix()
    S = Sim3(R, np.array([1.0, 2.0, 3.0]), 2.5)
    M = S.matrix()
    np.testing.assert_allclose(M[:3, :3], 2.5 * R, atol=1e-15)
    back = Sim3.from_matrix(M)
    assert back.scale() == pytest.approx(2.5, rel=1e-14)
    np.testing.assert_allclose(back.rotation(), R, atol=1e-14)
    p = RNG.normal(size=(4, 3))
    np.testing.assert_allclose(S.act(p), 2.5 * p @ R.T + [1, 2, 3], atol=1e-14)
    np.testing.assert_allclose(S.inverse().matrix(), np.linalg.inv(M), atol=1e-14)


@pytest.mark.parametrize("group,hat,dof", [(SE3, hat_se3, 6), (Sim3, hat_sim3, 7)])
def test_adjoint_and_interpolation(
    group: Any, hat: Callable[[np.ndarray], np.ndarray], dof: int
) -> None:
    a = group.exp(RNG.normal(size=dof) * 0.8)
    b = group.exp(RNG.normal(size=dof) * 0.8)
    x = RNG.normal(size=dof) * 0.3
    lhs = a.matrix() @ expm(hat(x)) @ np.linalg.inv(a.matrix())
    np.testing.assert_allclose(group.exp(a.adjoint() @ x).matrix(), lhs, atol=1e-11)
    # Interpolation against scipy's matrix logarithm of a^-1 b.
    A, B = a.matrix(), b.matrix()
    for s in [0.0, 0.25, 0.5, 1.0]:
        ref = A @ expm(s * np.real(logm(np.linalg.inv(A) @ B)))
        np.testing.assert_allclose(group.interpolate(a, b, s).matrix(), ref, atol=1e-9)


def test_so3_interpolation_matches_slerp() -> None:
    from scipy.spatial.transform import Slerp

    r = Rotation.from_rotvec([[0.1, 0.2, 0.3], [-1.0, 0.5, 2.0]])
    slerp = Slerp([0.0, 1.0], r)
    a, b = SO3.exp(r[0].as_rotvec()), SO3.exp(r[1].as_rotvec())
    for s in [0.0, 0.3, 0.5, 1.0]:
        np.testing.assert_allclose(
            SO3.interpolate(a, b, s).matrix(), slerp([s]).as_matrix()[0], atol=1e-12
        )


def test_act_reads_any_float_layout() -> None:
    T = random_se3()
    R, t = T.rotation(), T.translation()
    base = RNG.normal(size=(6, 5))
    views = {
        "column slice": base[:, 1:4],
        "row step": np.ascontiguousarray(base[:, :3])[::2],
        "reversed": np.ascontiguousarray(base[:, :3])[::-1],
        "fortran": np.asfortranarray(base[:, :3]),
        "int": np.arange(12).reshape(4, 3),
        "float32": base[:, :3].astype(np.float32),
        "list": base[:, :3].tolist(),
        "empty": np.zeros((0, 3)),
    }
    for name, p in views.items():
        ref = np.asarray(p, dtype=np.float64) @ R.T + t
        np.testing.assert_allclose(T.act(p), ref, atol=1e-12, err_msg=name)
    assert T.act(np.zeros((0, 3))).shape == (0, 3)


def test_shape_and_value_errors() -> None:
    T = SE3()
    with pytest.raises(ValueError, match=r"points: expected .*\(N, 3\).*got shape \(4, 2\)"):
        T.act(np.zeros((4, 2)))
    with pytest.raises(ValueError, match=r"points: .*got shape \(3,\)"):
        T.act(np.zeros(3))
    with pytest.raises(ValueError, match=r"xi: expected .*\(6,\)"):
        SE3.exp(np.zeros(7))
    with pytest.raises(ValueError, match=r"xi: expected .*\(7,\)"):
        Sim3.exp(np.zeros(6))
    with pytest.raises(ValueError, match=r"T: expected .*\(4, 4\)"):
        SE3.from_matrix(np.eye(3))
    with pytest.raises(ValueError, match="not a rotation"):
        SE3.from_matrix(np.diag([1.0, 1.0, -1.0, 1.0]))
    with pytest.raises(ValueError, match="not a rotation"):
        SE3(np.diag([1.0, 2.0, 1.0]), np.zeros(3))
    # A rotation printed with 6 significant digits passes the default tolerance, not a tight one.
    M = np.round(SE3.exp(np.r_[1.0, 2.0, 3.0, 0.4, -0.5, 0.6]).matrix(), 6)
    np.testing.assert_allclose(SE3.from_matrix(M).matrix(), M, atol=1e-5)
    with pytest.raises(ValueError, match="not a rotation"):
        SE3.from_matrix(M, tol=1e-9)
    with pytest.raises(ValueError, match=r"t: expected .*\(3,\)"):
        SE3(np.eye(3), np.zeros(4))
    with pytest.raises(ValueError, match="scale"):
        Sim3(np.eye(3), np.zeros(3), -1.0)
    with pytest.raises(ValueError, match="not a numeric array"):
        T.act("abc")


def test_pickle_and_copy() -> None:
    groups: list[Any] = [random_se3(), Sim3.exp(RNG.normal(size=7)), SO3.exp(rotvec(1.0))]
    for g in groups:
        for h in [pickle.loads(pickle.dumps(g)), copy.deepcopy(g), copy.copy(g)]:
            np.testing.assert_allclose(h.matrix(), g.matrix(), atol=1e-15)


NAN, INF = float("nan"), float("inf")


@pytest.mark.parametrize(
    "make,names",
    [
        (lambda: SE3(np.eye(3), [0.0, 0.0, INF]), "SE3: t must be a finite"),
        (lambda: SE3(np.eye(3), [NAN, 0.0, 0.0]), "SE3: t must be a finite"),
        (lambda: SE3(np.full((3, 3), NAN), np.zeros(3)), "non-finite"),
        (lambda: Sim3(np.eye(3), [NAN, 0.0, 0.0], 1.0), "Sim3: t must be a finite"),
        (lambda: Sim3(np.eye(3), np.zeros(3), NAN), "Sim3: scale must be finite"),
        (lambda: Sim3(np.eye(3), np.zeros(3), INF), "Sim3: scale must be finite"),
        (lambda: SO3.exp([0.0, NAN, 0.0]), "SO3.exp: omega must be a finite"),
        (lambda: SO3.exp([1e200, 0.0, 0.0]), "SO3.exp: omega"),
        (lambda: SE3.exp([0.0, 0.0, INF, 0.0, 0.0, 0.0]), "SE3.exp: xi must be a finite"),
        (lambda: SE3.exp([0.0, 0.0, 0.0, NAN, 0.0, 0.0]), "SE3.exp: xi must be a finite"),
        (lambda: Sim3.exp([NAN] + [0.0] * 6), "Sim3.exp: xi must be a finite"),
        (lambda: Sim3.exp([0.0] * 6 + [1000.0]), r"Sim3.exp: xi\[6\] = log\(scale\)"),
        (lambda: Sim3.exp([0.0] * 6 + [-1000.0]), r"Sim3.exp: xi\[6\] = log\(scale\)"),
        (lambda: SO3.from_matrix(2.0 * np.eye(3), NAN), "SO3.from_matrix: tol must be"),
        (lambda: SE3.from_matrix(np.eye(4), -1.0), "SE3.from_matrix: tol must be"),
        (lambda: Sim3.from_matrix(np.eye(4), NAN), "Sim3.from_matrix: tol must be"),
        (lambda: SO3.interpolate(SO3(), SO3(), NAN), "SO3.interpolate: s must be finite"),
        (lambda: SE3.interpolate(SE3(), SE3(), INF), "SE3.interpolate: s must be finite"),
        (lambda: Sim3.interpolate(Sim3(), Sim3(), NAN), "Sim3.interpolate: s must be finite"),
    ],
)
def test_non_finite_input_is_refused(make: Callable[[], Any], names: str) -> None:
    """Every constructor and factory refuses NaN / inf with ValueError naming the argument
    (a NaN tolerance would make every comparison false, that is accept anything)."""
    with pytest.raises(ValueError, match=names):
        make()


def test_large_finite_input_is_accepted() -> None:
    g = Sim3(np.eye(3), [1e150, 0.0, 0.0], 1e-3)
    np.testing.assert_allclose((g * g.inverse()).matrix(), np.eye(4), atol=1e-6)
    assert np.isfinite(SE3.exp([1e300, 0.0, 0.0, 0.0, 0.0, 0.0]).matrix()).all()
    assert Sim3.exp([0.0] * 6 + [600.0]).scale() == pytest.approx(np.exp(600.0))


@pytest.mark.parametrize("group,size", [(SO3, 3), (SE3, 4), (Sim3, 4)])
@pytest.mark.parametrize(
    "state,expected",
    [
        ((), r"state must be a 1-tuple \(T,\)"),
        ((np.eye(4), np.eye(4)), r"state must be a 1-tuple \(T,\)"),
        (np.eye(4), r"state must be a 1-tuple \(T,\)"),
        ((None,), r"state\[0\]: expected a float array of shape"),
        ((np.zeros((2, 2)),), r"state\[0\]: expected a float array of shape"),
    ],
)
def test_malformed_pickle_state_is_a_value_error(
    group: Any, size: int, state: Any, expected: str
) -> None:
    blank = group.__new__(group)
    with pytest.raises(ValueError, match=rf"^{group.__name__}\.__setstate__: {expected}"):
        blank.__setstate__(state)
    bad = np.full((size, size), NAN)
    with pytest.raises(ValueError, match="non-finite"):
        group.__new__(group).__setstate__((bad,))
    good = group.__new__(group)
    good.__setstate__((np.eye(size),))
    np.testing.assert_array_equal(good.matrix(), np.eye(size))
