"""The paper's published figures (docs/design.md section 9), set beside the suite's.

Table I is per KITTI raw drive; the drives that are KITTI tracking training sequences were
matched by frame count and calibration date (inferred, not checked against the raw files), so
a replay of those tracking sequences gets the paper's row. Tables II and III are over the 21
KITTI tracking training sequences with the real networks: a reference, not a like-for-like.
"""

from __future__ import annotations

#: KITTI tracking training sequence -> the paper's KITTI raw drive (Table I).
TRACKING_TO_DRIVE = {
    "0001": "2011_09_26_0009",
    "0003": "2011_09_26_0013",
    "0004": "2011_09_26_0014",
    "0018": "2011_09_29_0004",
    "0020": "2011_10_03_0047",
}
#: Table I, APE (m, Sim(3)): drive -> (ORB-SLAM3 RGB-D with estimated depth, MOTSLAM).
TABLE1_APE = {
    "2011_09_26_0009": (1.8770, 1.9570),
    "2011_09_26_0013": (1.0357, 0.4180),
    "2011_09_26_0014": (20.2488, 1.2950),
    "2011_09_26_0051": (5.0621, 2.0405),
    "2011_09_29_0004": (22.1048, 2.8533),
    "2011_10_03_0047": (156.3774, 20.8944),
}
#: Table II, MOTSLAM, AP (%) at IoU 0.25: (Easy, Moderate, Hard).
TABLE2_AP_BEV = (80.58, 71.85, 62.90)
TABLE2_AP_3D = (71.18, 63.56, 56.16)
#: Table III, MOTSLAM: MOTA/MOTP 2D (IoU 0.5) and 3D (IoU 0.25), fractions.
TABLE3 = {"mota_2d": 0.5996, "motp_2d": 0.8362, "mota_3d": 0.4666, "motp_3d": 0.7231}
