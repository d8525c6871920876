"""Objects of the synthetic world: classes, sizes, textured cuboids and their trajectories.

An object is a cuboid in its own frame (docs/design.md section 3.4): origin at the box's
geometric centre, x along the length (the front at +x), y down, z along the width. A
:class:`Track` holds its pose ``T_wo`` (object -> world) in every frame of a sequence.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from motslam.sim import textures
from motslam.sim.meshes import cuboid
from motslam.sim.renderer import Mesh

Array = npt.NDArray[np.float64]

#: Typical size (h, w, l) in metres of each KITTI class.
CLASS_SIZES: dict[str, tuple[float, float, float]] = {
    "Car": (1.5, 1.6, 3.9),
    "Van": (2.2, 1.9, 5.0),
    "Truck": (3.2, 2.5, 10.0),
    "Pedestrian": (1.75, 0.6, 0.8),
    "Cyclist": (1.7, 0.6, 1.8),
    "Person_sitting": (1.3, 0.6, 0.8),
    "Tram": (3.5, 2.6, 15.0),
    "Misc": (1.8, 1.5, 3.0),
}

#: Classes drawn with the person texture; the rest get vehicle textures.
PERSON_CLASSES = frozenset({"Pedestrian", "Cyclist", "Person_sitting"})


def sample_dims(rng: np.random.Generator, kind: str, spread: float = 0.06) -> Array:
    """Dimensions (h, w, l) of a ``kind`` object: the class size scaled by a few per cent."""
    base = np.asarray(CLASS_SIZES[kind], dtype=np.float64)
    return base * rng.uniform(1.0 - spread, 1.0 + spread, 3)


@dataclass
class Track:
    """One object over a sequence.

    ``track_id`` (>= 0, < 1000), ``kind`` (KITTI type), ``dims`` (h, w, l), ``T_wo (F,4,4)``
    pose in each frame, ``present (F,)`` whether the object exists in that frame, ``moving``
    whether it ever moves, ``texture_seed`` for its texture.
    """

    track_id: int
    kind: str
    dims: Array
    T_wo: Array
    present: npt.NDArray[np.bool_]
    moving: bool
    texture_seed: int


#: Atlas sizes (pixels a side) of person and vehicle textures.
PERSON_ATLAS, VEHICLE_ATLAS = 384, 512


def object_mesh(kind: str, dims: Array, seed: int) -> Mesh:
    """The cuboid of an object with dims (h, w, l), faces mapped to its texture atlas and a
    seeded offset into the shared detail texture."""
    height, width, length = (float(x) for x in dims)
    size = PERSON_ATLAS if kind in PERSON_CLASSES else VEHICLE_ATLAS
    off = np.random.default_rng([seed, 1]).uniform(0.0, 1.0, 2)
    return cuboid(
        np.array([length, height, width]),
        atlas=True,
        atlas_size=size,
        detail_offset=(off[0], off[1]),
    )


def object_texture(kind: str, seed: int) -> npt.NDArray[np.uint8]:
    """The seeded texture atlas of an object of class ``kind``."""
    rng = np.random.default_rng(seed)
    if kind in PERSON_CLASSES:
        return textures.person(rng, PERSON_ATLAS)
    colour = textures.BODY_COLOURS[int(rng.integers(len(textures.BODY_COLOURS)))]
    return textures.vehicle(rng, colour, VEHICLE_ATLAS)


def footprint_overlap(
    centre_a: Array, axes_a: Array, half_a: Array, centre_b: Array, axes_b: Array, half_b: Array
) -> npt.NDArray[np.bool_]:
    """Whether oriented rectangles overlap, frame by frame (separating axis test).

    ``centre (F,2)``, ``axes (F,2,2)`` (rows: unit length axis, unit width axis), ``half (2,)``
    half extents along those axes. Returns (F,) bool.
    """
    d = centre_b - centre_a
    sep = np.zeros(len(d), dtype=bool)
    for axes in (axes_a, axes_b):
        for k in range(2):
            n = axes[:, k]
            dist = np.abs(np.sum(d * n, axis=1))
            ra = np.abs(np.sum(axes_a * n[:, None, :], axis=2)) @ half_a
            rb = np.abs(np.sum(axes_b * n[:, None, :], axis=2)) @ half_b
            sep |= dist > ra + rb
    return ~sep
