"""Object classes shared by every part of motslam.

KITTI tracking labels name classes by string; masks and the C++ engine use small integers.
The integer ids extend KITTI-MOTS (1 = Car, 2 = Pedestrian) with the other classes we track,
so a KITTI-MOTS instance PNG (class * 1000 + instance) decodes with the same table.
"""

from __future__ import annotations

from motslam import _core

#: Class id -> KITTI type name (the engine's table, ``objects/object_classes.h``). 0 is the
#: background.
CLASS_NAMES: dict[int, str] = dict(_core.object_classes())
#: KITTI type name -> class id.
CLASS_IDS: dict[str, int] = {name: cid for cid, name in CLASS_NAMES.items()}
#: KITTI-MOTS value of pixels to ignore.
MOTS_IGNORE = 10000


def class_id(name: str) -> int:
    """The class id of a KITTI type name; raises ``ValueError`` for a type we do not track."""
    try:
        return CLASS_IDS[name]
    except KeyError:
        raise ValueError(
            f"unknown object class {name!r}; expected one of {sorted(CLASS_IDS)}"
        ) from None
