"""On-disk formats of motslam (docs/design.md section 4): KITTI calib, poses, labels, depth, masks.

Every reader raises ``ValueError`` naming the file and line for malformed input; writers
raise ``ValueError`` naming the argument for arrays of the wrong form.
"""

from __future__ import annotations

from motslam.data.calib import Calib, read_calib, write_calib
from motslam.data.depth import (
    DEPTH_SCALE,
    MAX_DEPTH,
    decode_depth,
    encode_depth,
    read_depth_png,
    write_depth_png,
)
from motslam.data.detections import (
    FCOS3D_TYPES,
    POINTRCNN_TYPES,
    read_fcos3d_detections,
    read_fcos3d_file,
    read_pointrcnn_detections,
    read_rrc_detections,
)
from motslam.data.images import image_size, read_image, write_image
from motslam.data.instances import (
    decode_instances,
    encode_instances,
    ignore_mask,
    read_instance_png,
    write_instance_png,
)
from motslam.data.kitti_tracking import KittiTrackingSequence, labels_in_camera
from motslam.data.oxts import oxts_to_camera_poses, oxts_to_imu_poses, read_oxts
from motslam.data.poses import read_kitti_poses, write_kitti_poses
from motslam.data.sequence import Sequence
from motslam.data.times import read_times, write_times
from motslam.data.tracking_labels import (
    TrackingLabels,
    read_tracking_labels,
    write_tracking_labels,
)
from motslam.data.tum import read_tum_trajectory, write_tum_trajectory

__all__ = [
    "DEPTH_SCALE",
    "FCOS3D_TYPES",
    "MAX_DEPTH",
    "POINTRCNN_TYPES",
    "Calib",
    "KittiTrackingSequence",
    "Sequence",
    "TrackingLabels",
    "decode_depth",
    "decode_instances",
    "encode_depth",
    "encode_instances",
    "ignore_mask",
    "image_size",
    "labels_in_camera",
    "oxts_to_camera_poses",
    "oxts_to_imu_poses",
    "read_calib",
    "read_depth_png",
    "read_fcos3d_detections",
    "read_fcos3d_file",
    "read_image",
    "read_instance_png",
    "read_kitti_poses",
    "read_oxts",
    "read_pointrcnn_detections",
    "read_rrc_detections",
    "read_times",
    "read_tracking_labels",
    "read_tum_trajectory",
    "write_calib",
    "write_depth_png",
    "write_image",
    "write_instance_png",
    "write_kitti_poses",
    "write_times",
    "write_tracking_labels",
    "write_tum_trajectory",
]
