"""KITTI calibration files (``calib.txt`` of a sequence folder, docs/design.md section 4).

Three spellings are read:

* KITTI object / raw-derived tracking files (as in ``kitti_tracking_train/calib``)::

      P0: 12 numbers ... P3: 12 numbers
      R0_rect: 9 numbers
      Tr_velo_to_cam: 12 numbers
      Tr_imu_to_velo: 12 numbers

* the official KITTI tracking devkit spelling: ``R_rect``, ``Tr_velo_cam``, ``Tr_imu_velo``
  (with or without a colon after the key);
* KITTI odometry files whose lines hold 12 numbers and no key: they are P0, P1, P2, P3 in
  order (the odometry snippets have only P0 and P1).

A 3x4 transform may also be given as 16 numbers (a 4x4 matrix whose last row is 0 0 0 1).
The odometry ``Tr:`` (velodyne -> rectified camera 0) is read as ``Tr_velo_to_cam`` (with no
``R0_rect``, which then counts as the identity). Keys we do not know (``calib_time:``,
``K_00:``, ...) are ignored.

Frames: ``cam0`` below is the rectified reference camera of KITTI (the frame of
``R0_rect * Tr_velo_to_cam * X_velo`` and of KITTI label locations). Rectified camera k is
cam0 translated: ``P_k = K_k [I | t_k]``, so ``x_camk = x_cam0 + t_k`` with
``t_k = K_k^-1 P_k[:, 3]`` (see :meth:`Calib.T_camk_cam0`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from motslam.data._text import (
    PathLike,
    fmt_row,
    iter_lines,
    location,
    parse_floats,
    write_text,
)

Matrix = npt.NDArray[np.float64]

# Key spellings -> Calib field.
_KEYS: dict[str, str] = {
    "P0": "P0",
    "P1": "P1",
    "P2": "P2",
    "P3": "P3",
    "P_rect_00": "P0",
    "P_rect_01": "P1",
    "P_rect_02": "P2",
    "P_rect_03": "P3",
    "R0_rect": "R0_rect",
    "R_rect": "R0_rect",
    "R_rect_00": "R0_rect",
    "Tr_velo_to_cam": "Tr_velo_to_cam",
    "Tr_velo_cam": "Tr_velo_to_cam",
    "Tr": "Tr_velo_to_cam",  # KITTI odometry: velodyne -> rectified camera 0 (no R0_rect)
    "Tr_imu_to_velo": "Tr_imu_to_velo",
    "Tr_imu_velo": "Tr_imu_to_velo",
}
_SHAPES: dict[str, tuple[int, int]] = {
    "P0": (3, 4),
    "P1": (3, 4),
    "P2": (3, 4),
    "P3": (3, 4),
    "R0_rect": (3, 3),
    "Tr_velo_to_cam": (3, 4),
    "Tr_imu_to_velo": (3, 4),
}


def _pad(T: Matrix) -> Matrix:
    """A 3x4 or 3x3 matrix padded to a 4x4 homogeneous one."""
    out = np.eye(4)
    out[: T.shape[0], : T.shape[1]] = T
    return out


def _as_matrix(value: npt.ArrayLike | None, name: str, shape: tuple[int, int]) -> Matrix | None:
    if value is None:
        return None
    array = np.array(value, dtype=np.float64)
    if array.shape == (4, 4) and shape == (3, 4):
        array = array[:3]
    if array.shape != shape:
        raise ValueError(f"Calib.{name}: expected shape {shape}, got {array.shape}")
    if not np.all(np.isfinite(array)):
        raise ValueError(f"Calib.{name}: expected finite numbers")
    return array


@dataclass
class Calib:
    """A KITTI calibration.

    Attributes:
        P2: (3, 4) projection of the left colour camera (the motslam camera), rectified.
        P0, P1, P3: (3, 4) projections of the other cameras, or None.
        R0_rect: (3, 3) rectifying rotation of camera 0, or None.
        Tr_velo_to_cam: (3, 4) velodyne -> (unrectified) camera 0, or None.
        Tr_imu_to_velo: (3, 4) IMU (oxts) -> velodyne, or None.
    """

    P2: Matrix
    P0: Matrix | None = None
    P1: Matrix | None = None
    P3: Matrix | None = None
    R0_rect: Matrix | None = None
    Tr_velo_to_cam: Matrix | None = None
    Tr_imu_to_velo: Matrix | None = None

    def __post_init__(self) -> None:
        for name, shape in _SHAPES.items():
            value = getattr(self, name)
            if name == "P2" and value is None:
                raise ValueError("Calib.P2: required, expected a (3, 4) matrix")
            setattr(self, name, _as_matrix(value, name, shape))

    @property
    def K(self) -> Matrix:
        """(3, 3) intrinsics of camera 2: the left 3x3 block of ``P2``."""
        return np.array(self.P2[:, :3])

    def projection(self, camera: int) -> Matrix:
        """The (3, 4) projection ``P<camera>``; raises ``ValueError`` when absent."""
        if camera not in (0, 1, 2, 3):
            raise ValueError(f"camera: expected 0, 1, 2 or 3, got {camera!r}")
        P = getattr(self, f"P{camera}")
        if P is None:
            raise ValueError(f"camera: this calibration has no P{camera}")
        return np.array(P)

    def camera_offset(self, camera: int = 2) -> npt.NDArray[np.float64]:
        """(3,) ``t_k = K_k^-1 P_k[:, 3]``: ``x_camk = x_cam0 + t_k`` (rectified frames).

        For KITTI camera 2 this is about (0.06, 0, 0) m: the centre of camera 2 lies at
        ``-t_k``, 6 cm left of camera 0. When the file has no ``P0`` and camera 0 is asked,
        the offset is zero.
        """
        if camera == 0 and self.P0 is None:
            return np.zeros(3)
        P = self.projection(camera)
        return np.asarray(np.linalg.solve(P[:, :3], P[:, 3]), dtype=np.float64)

    def T_camk_cam0(self, camera: int = 2) -> Matrix:
        """(4, 4) rectified camera 0 -> rectified camera ``camera``: ``[I | t_k]``."""
        T = np.eye(4)
        T[:3, 3] = self.camera_offset(camera)
        return T

    @property
    def T_cam_imu(self) -> Matrix:
        """(4, 4) IMU -> rectified camera 0: ``R0_rect * Tr_velo_to_cam * Tr_imu_to_velo``.

        A missing ``R0_rect`` counts as the identity; missing ``Tr_*`` raise ``ValueError``.
        """
        missing = [n for n in ("Tr_velo_to_cam", "Tr_imu_to_velo") if getattr(self, n) is None]
        if missing:
            raise ValueError(f"Calib: T_cam_imu needs {' and '.join(missing)}, absent here")
        assert self.Tr_velo_to_cam is not None and self.Tr_imu_to_velo is not None
        R0 = _pad(self.R0_rect) if self.R0_rect is not None else np.eye(4)
        return R0 @ _pad(self.Tr_velo_to_cam) @ _pad(self.Tr_imu_to_velo)


def _values_to_matrix(
    values: npt.NDArray[np.float64], field: str, path: PathLike, lineno: int
) -> Matrix:
    rows, cols = _SHAPES[field]
    if not np.all(np.isfinite(values)):
        raise ValueError(f"{location(path, lineno)}: {field} has non-finite numbers")
    if values.size == rows * cols:
        return values.reshape(rows, cols)
    if cols == 4 and values.size == 16:
        T = values.reshape(4, 4)
        if not np.allclose(T[3], [0.0, 0.0, 0.0, 1.0]):
            raise ValueError(
                f"{location(path, lineno)}: {field} given as 16 numbers must end in 0 0 0 1"
            )
        return T[:3]
    expected = f"{rows * cols}" + (" (or 16)" if cols == 4 else "")
    raise ValueError(
        f"{location(path, lineno)}: expected {expected} numbers for {field}, got {values.size}"
    )


def read_calib(path: PathLike) -> Calib:
    """Read a KITTI calibration file (any spelling in the module docstring).

    A file without ``P2`` but with ``P0`` (a grayscale odometry calibration) gives
    ``P2 = P0``, so that :attr:`Calib.K` is the intrinsics of the camera the file describes.
    Raises ``ValueError`` naming the file and line for a malformed line, and naming the file
    when no projection matrix is present at all.
    """
    found: dict[str, Matrix] = {}
    unkeyed = 0
    for lineno, tokens in iter_lines(path):
        head = tokens[0]
        key = head[:-1] if head.endswith(":") else head
        if key in _KEYS:
            field = _KEYS[key]
            values = parse_floats(tokens[1:], path, lineno, what=key)
        elif head.endswith(":") or not _is_number(head):
            continue  # a key we do not use
        else:
            if unkeyed >= 4:
                raise ValueError(f"{location(path, lineno)}: more than 4 unkeyed P matrices")
            field = f"P{unkeyed}"
            unkeyed += 1
            values = parse_floats(tokens, path, lineno, count=12, what=field)
        if field in found:
            raise ValueError(f"{location(path, lineno)}: {field} given twice")
        found[field] = _values_to_matrix(values, field, path, lineno)
    if "P2" not in found:
        if "P0" not in found:
            raise ValueError(f"{path}: no P2 (nor P0) projection matrix found")
        found["P2"] = found["P0"].copy()
    return Calib(**found)


def _is_number(token: str) -> bool:
    try:
        float(token)
    except ValueError:
        return False
    return True


def write_calib(path: PathLike, calib: Calib) -> None:
    """Write ``calib`` in the KITTI object spelling (``P0:`` .. ``Tr_imu_to_velo:``).

    Absent (None) matrices are left out; numbers are written so they read back exactly.
    """
    lines = []
    for name in ("P0", "P1", "P2", "P3", "R0_rect", "Tr_velo_to_cam", "Tr_imu_to_velo"):
        value = getattr(calib, name)
        if value is not None:
            lines.append(f"{name}: {fmt_row(value)}")
    write_text(path, lines)
