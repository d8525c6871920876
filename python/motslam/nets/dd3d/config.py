"""The configuration values of the official KITTI DLA-34 DD3D model (TRI-ML/dd3d).

Gathered from ``configs/experiments/dd3d_kitti_dla34.yaml``, ``configs/models/dd3d.yaml``,
``configs/meta_arch/dd3d.yaml``, ``configs/feature_extractors/dla34_fpn.yaml``,
``configs/feature_extractors/d2_fpn.yaml`` and ``configs/train_datasets/kitti_3d.yaml``.
"""

from __future__ import annotations

#: DD3D's contiguous class index -> KITTI type name (``VALID_CLASS_NAMES`` of kitti_3d/build.py).
DD3D_CLASSES: tuple[str, ...] = ("Car", "Pedestrian", "Cyclist", "Van", "Truck")

#: ``CANONICAL_BOX3D_SIZES`` (width, length, height) in metres for the five classes.
CANONICAL_BOX3D_SIZES: tuple[tuple[float, float, float], ...] = (
    (1.61876949, 3.89154523, 1.52969237),  # Car
    (0.62806586, 0.82038497, 1.76784787),  # Pedestrian
    (0.56898187, 1.77149234, 1.7237099),  # Cyclist
    (1.9134491, 5.15499603, 2.18998422),  # Van
    (2.61168401, 9.22692319, 3.36492722),  # Truck
)

#: Per-FPN-level depth statistics (P3..P7) that initialise the depth ``Scale``/``Offset``.
MEAN_DEPTH_PER_LEVEL: tuple[float, ...] = (32.594, 15.178, 8.424, 5.004, 4.662)
STD_DEPTH_PER_LEVEL: tuple[float, ...] = (14.682, 7.139, 4.345, 2.399, 2.587)

#: Input normalisation: BGR order, ImageNet mean and std on 0..255 values.
PIXEL_MEAN_BGR: tuple[float, float, float] = (103.530, 116.280, 123.675)
PIXEL_STD_BGR: tuple[float, float, float] = (57.375, 57.120, 58.395)

#: Norms: backbone and FPN FrozenBN, FCOS2D towers BN (SyncBN in training), FCOS3D FrozenBN.
BACKBONE_NORM = "FrozenBN"
FPN_NORM = "FrozenBN"
FCOS2D_NORM = "BN"
FCOS3D_NORM = "FrozenBN"

FPN_CHANNELS = 256
NUM_TOWER_CONVS = 4
BOX2D_SCALE_INIT_FACTOR = 1.0
DEPTH_SCALE_INIT_FACTOR = 0.3
PROJ_CTR_SCALE_INIT_FACTOR = 1.0

#: ``SCALE_DEPTH_BY_FOCAL_LENGTHS_FACTOR``: depth = raw / (|(1/fx, 1/fy)| * 500).
DEPTH_FOCAL_FACTOR = 500.0
MIN_DEPTH = 0.1
MAX_DEPTH = 80.0

#: FCOS2D inference (``THRESH_WITH_CTR`` True) and the KITTI NMS threshold (0.75).
PRE_NMS_THRESH = 0.05
PRE_NMS_TOPK = 1000
POST_NMS_TOPK = 100
NMS_THRESH = 0.75

#: ``INPUT.RESIZE.MIN_SIZE_TEST``: the official test resolution has a 384-pixel short side.
MIN_SIZE_TEST = 384
