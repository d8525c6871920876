"""
motslam C++ engine
"""

from __future__ import annotations
import collections.abc
import numpy
import numpy.typing
import typing

__all__: list[str] = [
    "Box3dKalmanFilter",
    "Config",
    "ORB_TH_HIGH",
    "ORB_TH_LOW",
    "OrbExtractor",
    "OrbFeatures",
    "PinholeCamera",
    "PoseOptimizationResult",
    "SE3",
    "SO3",
    "Sim3",
    "SortConfig",
    "SortTracker",
    "StepResult",
    "System",
    "Track",
    "TrackedObject",
    "World3dOptions",
    "World3dTracker",
    "box3d_corners",
    "box3d_to_pose",
    "check_frame",
    "config_fields",
    "detection_track_ids",
    "get_num_threads",
    "giou_3d",
    "hamming_distance",
    "iou_3d",
    "label_keypoints",
    "label_keypoints_in_boxes",
    "linear_assignment",
    "match_descriptors",
    "object_classes",
    "octave_inv_sigma2",
    "optimize_pose",
    "pose_to_box3d",
    "project_box3d",
    "set_num_threads",
    "world_box",
]

class SO3:
    """
    Rotation in 3D, stored as a unit quaternion.
    """
    @staticmethod
    def exp(xi: typing.Any) -> SO3:
        """
        Exponential map of a tangent vector omega (3,): axis * angle in radians.
        """
    @staticmethod
    def from_matrix(T: typing.Any, tol: typing.SupportsFloat | typing.SupportsIndex = 1e-05) -> SO3:
        """
        From its matrix; raises ValueError when the rotation block is not a rotation within tol (max |R^T R - I| and |det R - 1|). The default admits matrices printed with 6 significant digits, as in KITTI files.
        """
    @staticmethod
    def interpolate(a: SO3, b: SO3, s: typing.SupportsFloat | typing.SupportsIndex) -> SO3:
        """
        Geodesic interpolation a * exp(s * log(a^-1 * b)): a at s=0, b at s=1.
        """
    def __copy__(self) -> SO3: ...
    def __deepcopy__(self, memo: dict) -> SO3: ...
    def __getstate__(
        self,
    ) -> tuple[typing.Annotated[numpy.typing.NDArray[numpy.float64], "[3, 3]"]]: ...
    def __init__(self) -> None:
        """
        The identity.
        """
    def __mul__(self, arg0: SO3) -> SO3:
        """
        Composition: (a * b).act(p) == a.act(b.act(p)).
        """
    def __repr__(self) -> str: ...
    def __setstate__(self, arg0: typing.Any) -> None: ...
    def act(self, points: typing.Any) -> numpy.typing.NDArray[numpy.float64]:
        """
        Transforms points (N, 3) -> (N, 3). float64 input is read in place.
        """
    def adjoint(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[3, 3]"]:
        """
        Adjoint matrix Ad: g * exp(x) * g^-1 == exp(Ad @ x).
        """
    def inverse(self) -> SO3:
        """
        The inverse transform.
        """
    def log(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[3, 1]"]:
        """
        Logarithm, the tangent omega (3,): axis * angle in radians.
        """
    def matrix(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[3, 3]"]:
        """
        The matrix representation.
        """
    def quaternion(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[4, 1]"]:
        """
        Unit quaternion [qx, qy, qz, qw] (scalar last, as scipy's Rotation.as_quat).
        """

class SE3:
    """
    Rigid transform p -> R p + t. Name instances by the frames they map: T_wc maps camera points to the world.
    """
    @staticmethod
    def exp(xi: typing.Any) -> SE3:
        """
        Exponential map of a tangent vector xi (6,) = [v (translation part), omega (rotation part)].
        """
    @staticmethod
    def from_matrix(T: typing.Any, tol: typing.SupportsFloat | typing.SupportsIndex = 1e-05) -> SE3:
        """
        From its matrix; raises ValueError when the rotation block is not a rotation within tol (max |R^T R - I| and |det R - 1|). The default admits matrices printed with 6 significant digits, as in KITTI files.
        """
    @staticmethod
    def interpolate(a: SE3, b: SE3, s: typing.SupportsFloat | typing.SupportsIndex) -> SE3:
        """
        Geodesic interpolation a * exp(s * log(a^-1 * b)): a at s=0, b at s=1.
        """
    def __copy__(self) -> SE3: ...
    def __deepcopy__(self, memo: dict) -> SE3: ...
    def __getstate__(
        self,
    ) -> tuple[typing.Annotated[numpy.typing.NDArray[numpy.float64], "[4, 4]"]]: ...
    @typing.overload
    def __init__(self) -> None:
        """
        The identity.
        """
    @typing.overload
    def __init__(self, R: typing.Any, t: typing.Any) -> None:
        """
        From a rotation matrix R (3, 3) and translation t (3,); raises ValueError when R is not a rotation.
        """
    def __mul__(self, arg0: SE3) -> SE3:
        """
        Composition: (a * b).act(p) == a.act(b.act(p)).
        """
    def __repr__(self) -> str: ...
    def __setstate__(self, arg0: typing.Any) -> None: ...
    def act(self, points: typing.Any) -> numpy.typing.NDArray[numpy.float64]:
        """
        Transforms points (N, 3) -> (N, 3). float64 input is read in place.
        """
    def adjoint(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[6, 6]"]:
        """
        Adjoint matrix Ad: g * exp(x) * g^-1 == exp(Ad @ x).
        """
    def inverse(self) -> SE3:
        """
        The inverse transform.
        """
    def log(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[6, 1]"]:
        """
        Logarithm, the tangent xi (6,) = [v (translation part), omega (rotation part)].
        """
    def matrix(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[4, 4]"]:
        """
        The matrix representation.
        """
    def rotation(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[3, 3]"]:
        """
        R (3, 3).
        """
    def so3(self) -> SO3:
        """
        The rotation as an SO3.
        """
    def translation(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[3, 1]"]:
        """
        t (3,).
        """

class Sim3:
    """
    Similarity transform p -> s R p + t (s > 0).
    """
    @staticmethod
    def exp(xi: typing.Any) -> Sim3:
        """
        Exponential map of a tangent vector xi (7,) = [v (translation part), omega (rotation part), sigma = log s].
        """
    @staticmethod
    def from_matrix(
        T: typing.Any, tol: typing.SupportsFloat | typing.SupportsIndex = 1e-05
    ) -> Sim3:
        """
        From its matrix; raises ValueError when the rotation block is not a rotation within tol (max |R^T R - I| and |det R - 1|). The default admits matrices printed with 6 significant digits, as in KITTI files.
        """
    @staticmethod
    def interpolate(a: Sim3, b: Sim3, s: typing.SupportsFloat | typing.SupportsIndex) -> Sim3:
        """
        Geodesic interpolation a * exp(s * log(a^-1 * b)): a at s=0, b at s=1.
        """
    def __copy__(self) -> Sim3: ...
    def __deepcopy__(self, memo: dict) -> Sim3: ...
    def __getstate__(
        self,
    ) -> tuple[typing.Annotated[numpy.typing.NDArray[numpy.float64], "[4, 4]"]]: ...
    @typing.overload
    def __init__(self) -> None:
        """
        The identity.
        """
    @typing.overload
    def __init__(
        self, R: typing.Any, t: typing.Any, scale: typing.SupportsFloat | typing.SupportsIndex = 1.0
    ) -> None:
        """
        From a rotation R (3, 3), translation t (3,) and scale > 0; raises ValueError otherwise.
        """
    def __mul__(self, arg0: Sim3) -> Sim3:
        """
        Composition: (a * b).act(p) == a.act(b.act(p)).
        """
    def __repr__(self) -> str: ...
    def __setstate__(self, arg0: typing.Any) -> None: ...
    def act(self, points: typing.Any) -> numpy.typing.NDArray[numpy.float64]:
        """
        Transforms points (N, 3) -> (N, 3). float64 input is read in place.
        """
    def adjoint(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[7, 7]"]:
        """
        Adjoint matrix Ad: g * exp(x) * g^-1 == exp(Ad @ x).
        """
    def inverse(self) -> Sim3:
        """
        The inverse transform.
        """
    def log(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[7, 1]"]:
        """
        Logarithm, the tangent xi (7,) = [v (translation part), omega (rotation part), sigma = log s].
        """
    def matrix(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[4, 4]"]:
        """
        The matrix representation.
        """
    def rotation(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[3, 3]"]:
        """
        R (3, 3), without the scale.
        """
    def scale(self) -> float:
        """
        s > 0.
        """
    def so3(self) -> SO3:
        """
        The rotation as an SO3.
        """
    def translation(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[3, 1]"]:
        """
        t (3,).
        """

class PinholeCamera:
    """
    Pinhole camera without distortion. Pixels: u right, v down, the centre of the top-left pixel at (0, 0); camera frame x right, y down, z forward.
    """
    @staticmethod
    def from_K(
        K: typing.Any,
        width: typing.SupportsInt | typing.SupportsIndex,
        height: typing.SupportsInt | typing.SupportsIndex,
    ) -> PinholeCamera:
        """
        From an intrinsic matrix (its skew is ignored).
        """
    def K(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[3, 3]"]:
        """
        Intrinsic matrix (3, 3).
        """
    def __getstate__(self) -> tuple[float, float, float, float, int, int]: ...
    def __init__(
        self,
        fx: typing.SupportsFloat | typing.SupportsIndex,
        fy: typing.SupportsFloat | typing.SupportsIndex,
        cx: typing.SupportsFloat | typing.SupportsIndex,
        cy: typing.SupportsFloat | typing.SupportsIndex,
        width: typing.SupportsInt | typing.SupportsIndex,
        height: typing.SupportsInt | typing.SupportsIndex,
    ) -> None:
        """
        Raises ValueError unless fx, fy > 0 and width, height > 0.
        """
    def __repr__(self) -> str: ...
    def __setstate__(self, arg0: tuple) -> None: ...
    def in_image(
        self, uv: typing.Any, border: typing.SupportsFloat | typing.SupportsIndex = 0.0
    ) -> numpy.typing.NDArray[numpy.bool]:
        """
        (N,) bool: border <= u < width - border and border <= v < height - border.
        """
    def project(self, points_c: typing.Any) -> numpy.typing.NDArray[numpy.float64]:
        """
        Pixels (N, 2) of camera-frame points (N, 3); NaN rows for points with z <= 0.
        """
    def project_jacobian(self, points_c: typing.Any) -> numpy.typing.NDArray[numpy.float64]:
        """
        d(u, v)/d(x, y, z) for each point: (N, 2, 3).
        """
    def unproject(self, uv: typing.Any, depth: typing.Any) -> numpy.typing.NDArray[numpy.float64]:
        """
        Camera-frame points (N, 3) of pixels uv (N, 2) at depth (N,) (their z).
        """
    @property
    def cx(self) -> float: ...
    @property
    def cy(self) -> float: ...
    @property
    def fx(self) -> float: ...
    @property
    def fy(self) -> float: ...
    @property
    def height(self) -> int: ...
    @property
    def width(self) -> int: ...

class OrbFeatures:
    """
    ORB keypoints and descriptors of one image, one row per keypoint.
    """
    def __len__(self) -> int: ...
    @property
    def angles(self) -> numpy.typing.NDArray[numpy.float32]:
        """
        (N,) float32: orientation in degrees in [0, 360), from +u towards +v.
        """
    @property
    def descriptors(self) -> numpy.typing.NDArray[numpy.uint8]:
        """
        (N, 32) uint8: 256-bit rBRIEF descriptors.
        """
    @property
    def keypoints(self) -> numpy.typing.NDArray[numpy.float64]:
        """
        (N, 2) float64: pixel (u, v) in level-0 (full-image) coordinates.
        """
    @property
    def octaves(self) -> numpy.typing.NDArray[numpy.int32]:
        """
        (N,) int32: pyramid level.
        """
    @property
    def responses(self) -> numpy.typing.NDArray[numpy.float32]:
        """
        (N,) float32: FAST score.
        """
    @property
    def sizes(self) -> numpy.typing.NDArray[numpy.float32]:
        """
        (N,) float32: patch diameter in level-0 pixels (31 * 1.2**octave).
        """

class OrbExtractor:
    """
    ORB-SLAM-style ORB extractor: scale pyramid, FAST per cell with a fallback threshold, quadtree spread per level, intensity-centroid orientation, rBRIEF descriptors. Deterministic.
    """
    def __init__(
        self,
        n_features: typing.SupportsInt | typing.SupportsIndex = 2000,
        scale_factor: typing.SupportsFloat | typing.SupportsIndex = 1.2,
        n_levels: typing.SupportsInt | typing.SupportsIndex = 8,
        ini_fast: typing.SupportsInt | typing.SupportsIndex = 20,
        min_fast: typing.SupportsInt | typing.SupportsIndex = 7,
    ) -> None:
        """
        ValueError unless n_features >= 1, scale_factor > 1, n_levels >= 1 and 1 <= min_fast <= ini_fast <= 255.
        """
    def extract(self, image: typing.Any, mask: typing.Any = None) -> OrbFeatures:
        """
        Features of a uint8 image (H, W) grey or (H, W, 3) RGB, without the GIL. mask: optional (H, W) uint8/bool; keypoints on mask 0 are dropped before the spread, so the budget goes elsewhere.
        """
    @property
    def features_per_level(self) -> numpy.typing.NDArray[numpy.int32]:
        """
        (L,) int32: keypoint budget per level (geometric, summing to n_features).
        """
    @property
    def ini_fast(self) -> int: ...
    @property
    def level_sigma2(self) -> numpy.typing.NDArray[numpy.float64]:
        """
        (L,) float64: scale_factors**2, the position variance per level in px^2.
        """
    @property
    def min_fast(self) -> int: ...
    @property
    def n_features(self) -> int: ...
    @property
    def n_levels(self) -> int: ...
    @property
    def scale_factor(self) -> float: ...
    @property
    def scale_factors(self) -> numpy.typing.NDArray[numpy.float64]:
        """
        (L,) float64: scale_factor**level.
        """

class PoseOptimizationResult:
    """
    Result of optimize_pose: the world -> camera pose and the inliers.
    """
    def __repr__(self) -> str: ...
    @property
    def T_cw(self) -> SE3:
        """
        Optimised world -> camera pose (SE3).
        """
    @property
    def inliers(self) -> numpy.typing.NDArray[numpy.bool]:
        """
        (N,) bool: chi2 <= chi2_threshold after the last pass.
        """
    @property
    def iterations(self) -> int:
        """
        Levenberg-Marquardt iterations over all passes.
        """
    @property
    def num_inliers(self) -> int: ...
    @property
    def passes_run(self) -> int: ...
    @property
    def success(self) -> bool:
        """
        False when too few correspondences lay in front of the camera (then T_cw is the initial pose and no correspondence an inlier) or a solve failed.
        """

class SortConfig:
    """
    Settings of SortTracker (see sort_tracker.h).
    """
    def __init__(
        self,
        iou_threshold: typing.SupportsFloat | typing.SupportsIndex = 0.3,
        max_age: typing.SupportsInt | typing.SupportsIndex = 8,
        min_hits: typing.SupportsInt | typing.SupportsIndex = 1,
        class_aware: bool = True,
        persistent_confirmation: bool = True,
    ) -> None:
        """
        Raises ValueError naming the field unless 0 <= iou_threshold <= 1, max_age >= 0 and min_hits >= 0.
        """
    def __repr__(self) -> str: ...
    @property
    def class_aware(self) -> bool:
        """
        A detection only matches tracks of its label.
        """
    @class_aware.setter
    def class_aware(self, arg0: bool) -> None: ...
    @property
    def iou_threshold(self) -> float:
        """
        Matches with IoU below this are rejected.
        """
    @iou_threshold.setter
    def iou_threshold(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None: ...
    @property
    def max_age(self) -> int:
        """
        The paper's delta: a track unseen for more frames than this is erased.
        """
    @max_age.setter
    def max_age(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None: ...
    @property
    def min_hits(self) -> int:
        """
        Matches in a row (after the creating detection) before confirmation.
        """
    @min_hits.setter
    def min_hits(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None: ...
    @property
    def persistent_confirmation(self) -> bool:
        """
        A confirmed track stays confirmed until erased.
        """
    @persistent_confirmation.setter
    def persistent_confirmation(self, arg0: bool) -> None: ...

class Track:
    """
    One live track of SortTracker (read-only).
    """
    def __repr__(self) -> str: ...
    @property
    def age(self) -> int:
        """
        Frames since creation.
        """
    @property
    def box(self) -> numpy.typing.NDArray[numpy.float64]:
        """
        (4,) x1 y1 x2 y2: the filter's box (fused, new, or predicted when unmatched).
        """
    @property
    def confirmed(self) -> bool: ...
    @property
    def detection_index(self) -> int:
        """
        This frame's detection it was matched to or created from; -1 when none.
        """
    @property
    def hit_streak(self) -> int:
        """
        Matched detections in a row.
        """
    @property
    def hits(self) -> int:
        """
        Matched detections, the creating one not counted.
        """
    @property
    def label(self) -> int:
        """
        Class id of the detection that created it.
        """
    @property
    def score(self) -> float:
        """
        Score of its last matched detection.
        """
    @property
    def time_since_update(self) -> int:
        """
        Frames since its last detection (0 = this frame).
        """
    @property
    def track_id(self) -> int:
        """
        Stable id >= 1.
        """

class SortTracker:
    """
    SORT multi-object tracker of 2D boxes: a Kalman filter per track on [u, v, s, r, du, dv, ds],
    Hungarian assignment on 1 - IoU with an IoU gate, tracks erased after more than max_age frames
    unseen, confirmed after min_hits matches in a row. Follows abewley's sort.py; see
    cpp/include/motslam/objects/sort_tracker.h for the exact rules.
    """
    def __init__(
        self,
        config: SortConfig = ...,
        high_score: typing.SupportsFloat | typing.SupportsIndex = 0.0,
    ) -> None:
        """
        high_score: detections scoring under it only extend tracks the first stage left unmatched (ByteTrack's second stage) and never start one; 0: off (sort.py).
        """
    def reset(self) -> None:
        """
        No tracks, frame_count 0, ids restart at 1.
        """
    def tracks(self) -> list[Track]:
        """
        The live tracks after the last update.
        """
    def update(self, boxes: typing.Any, scores: typing.Any, labels: typing.Any) -> list[Track]:
        """
        Tracks one frame: boxes (N, 4) x1 y1 x2 y2 (x2 > x1, y2 > y1, finite), scores (N,), labels (N,) integer class ids. Returns all live tracks in id order. Raises ValueError naming the argument for bad input (the tracker is then unchanged).
        """
    @property
    def config(self) -> SortConfig: ...
    @property
    def frame_count(self) -> int: ...
    @property
    def high_score(self) -> float: ...

class Box3dKalmanFilter:
    """
    AB3DMOT's constant-velocity Kalman filter on [x, y, z, yaw, l, w, h, vx, vy, vz] (see
    cpp/include/motslam/objects/box3d_kalman_filter.h for the matrices and the yaw correction).
    """
    @staticmethod
    def F() -> numpy.typing.NDArray[numpy.float64]: ...
    @staticmethod
    def P0() -> numpy.typing.NDArray[numpy.float64]: ...
    @staticmethod
    def Q() -> numpy.typing.NDArray[numpy.float64]: ...
    @staticmethod
    def R() -> numpy.typing.NDArray[numpy.float64]: ...
    @staticmethod
    def corrected_yaw(
        predicted: typing.SupportsFloat | typing.SupportsIndex,
        measured: typing.SupportsFloat | typing.SupportsIndex,
    ) -> float: ...
    def __init__(self, z: typing.Any) -> None:
        """
        A filter born at the measurement z (7,), zero velocity.
        """
    def predict(self) -> None: ...
    def update(self, z: typing.Any) -> None: ...
    @property
    def P(self) -> numpy.typing.NDArray[numpy.float64]:
        """
        (10, 10) the covariance.
        """
    @property
    def x(self) -> numpy.typing.NDArray[numpy.float64]:
        """
        (10,) the state.
        """

class World3dOptions:
    """
    Settings of World3dTracker (world3d_tracker.h; Config.world3d_*).
    """
    def __init__(
        self,
        giou_threshold: typing.SupportsFloat | typing.SupportsIndex = -0.2,
        iou_threshold: typing.SupportsFloat | typing.SupportsIndex = 0.3,
        high_score: typing.SupportsFloat | typing.SupportsIndex = 0.9,
        low_score: typing.SupportsFloat | typing.SupportsIndex = 0.9,
        max_distance: typing.SupportsFloat | typing.SupportsIndex = 10.0,
        max_age: typing.SupportsInt | typing.SupportsIndex = 2,
        min_hits: typing.SupportsInt | typing.SupportsIndex = 3,
    ) -> None: ...
    def __repr__(self) -> str: ...
    @property
    def giou_threshold(self) -> float: ...
    @property
    def high_score(self) -> float: ...
    @property
    def iou_threshold(self) -> float: ...
    @property
    def low_score(self) -> float: ...
    @property
    def max_age(self) -> int: ...
    @property
    def max_distance(self) -> float: ...
    @property
    def min_hits(self) -> int: ...

class World3dTracker:
    """
    World-frame 3D multi-object tracker (Config.association "world3d"): AB3DMOT's 3D Kalman filter
    and 3D GIoU with Hungarian assignment, a low-score second stage, 2D IoU for detections without a
    3D box. Returns SortTracker's Track rows; see cpp/include/motslam/objects/world3d_tracker.h.
    """
    def __init__(self, options: World3dOptions = ...) -> None: ...
    def forget_world(self) -> None: ...
    def fuse(self, T_wc: SE3) -> None:
        """
        Fuses the last update's 3D boxes with the frame's final camera -> world pose.
        """
    def reset(self) -> None: ...
    def tracks(self) -> list[Track]: ...
    def update(
        self,
        boxes: typing.Any,
        scores: typing.Any,
        labels: typing.Any,
        boxes3d: typing.Any,
        T_wc: SE3,
    ) -> list[Track]:
        """
        Associates one frame: boxes (N, 4), scores (N,), labels (N,), boxes3d (N, 7) camera-frame [x, y, z, h, w, l, ry] (NaN rows: none) under the camera -> world pose T_wc. Returns all live tracks in id order.
        """
    def world_box_of(self, track_id: typing.SupportsInt | typing.SupportsIndex) -> typing.Any:
        """
        The track's 3D state [x, y, z, yaw, l, w, h], or None.
        """
    @property
    def frame_count(self) -> int: ...

class Config:
    """
    Settings of the SLAM system. Config(**kwargs) sets any of the attributes below, e.g.
    Config(camera=PinholeCamera(fx, fy, cx, cy, w, h), mode="rgbd"). Defaults are ORB-SLAM3's.
    check() raises ValueError naming the first setting out of its range.
    """
    def __init__(self, **kwargs) -> None: ...
    def check(self) -> None:
        """
        Raises ValueError 'Config.<name>: expected <form>, got <value>' for the first setting out of its range or breaking a rule between settings.
        """
    @property
    def association(self) -> str:
        """
        motslam mode: 'sort2d' (default: SORT on the 2D boxes, the paper's) or 'world3d' (3D Kalman filter and 3D GIoU in the SLAM world frame, a low-score stage, 2D IoU for detections without a 3D box).
        """
    @association.setter
    def association(self, arg1: str) -> None: ...
    @property
    def ba_function_tolerance(self) -> float:
        """
        The local BA's rounds stop once an iteration lowers the cost by less than this fraction (Ceres' function_tolerance; its default is 1e-6).
        """
    @ba_function_tolerance.setter
    def ba_function_tolerance(self, arg1: typing.SupportsFloat | typing.SupportsIndex) -> None: ...
    @property
    def ba_iterations_refine(self) -> int:
        """
        Iterations of a second round, without outliers or robust loss (0, as ORB-SLAM3: none; ORB-SLAM2: 10).
        """
    @ba_iterations_refine.setter
    def ba_iterations_refine(self, arg1: typing.SupportsInt | typing.SupportsIndex) -> None: ...
    @property
    def ba_iterations_robust(self) -> int:
        """
        Levenberg-Marquardt iterations of the local BA's robust round (ORB-SLAM3: 10; ORB-SLAM2: 5).
        """
    @ba_iterations_robust.setter
    def ba_iterations_robust(self, arg1: typing.SupportsInt | typing.SupportsIndex) -> None: ...
    @property
    def ba_threads(self) -> int:
        """
        Ceres threads of the local BA (1: with the mapping thread, the tracking keeps the other core); the built-in solver uses one.
        """
    @ba_threads.setter
    def ba_threads(self, arg1: typing.SupportsInt | typing.SupportsIndex) -> None: ...
    @property
    def ba_use_ceres(self) -> bool:
        """
        Solve the local BA with Ceres' DENSE_SCHUR, the reference, instead of the built-in Schur-complement Levenberg-Marquardt that follows its steps.
        """
    @ba_use_ceres.setter
    def ba_use_ceres(self, arg1: bool) -> None: ...
    @property
    def camera(self) -> PinholeCamera:
        """
        PinholeCamera of the input images.
        """
    @camera.setter
    def camera(self, arg0: PinholeCamera) -> None: ...
    @property
    def close_depth(self) -> float:
        """
        Keypoints nearer than this (m) are close: they drive the keyframe decision and are lifted first.
        """
    @close_depth.setter
    def close_depth(self, arg1: typing.SupportsFloat | typing.SupportsIndex) -> None: ...
    @property
    def close_tracked_min(self) -> int:
        """
        A keyframe is needed when fewer close points than this are tracked ... (ORB-SLAM: 100).
        """
    @close_tracked_min.setter
    def close_tracked_min(self, arg1: typing.SupportsInt | typing.SupportsIndex) -> None: ...
    @property
    def close_untracked_min(self) -> int:
        """
        ... and more close keypoints than this are not (ORB-SLAM: 70).
        """
    @close_untracked_min.setter
    def close_untracked_min(self, arg1: typing.SupportsInt | typing.SupportsIndex) -> None: ...
    @property
    def covisibility_min_weight(self) -> int:
        """
        Covisibility edges need this many shared points (ORB-SLAM: 15).
        """
    @covisibility_min_weight.setter
    def covisibility_min_weight(self, arg1: typing.SupportsInt | typing.SupportsIndex) -> None: ...
    @property
    def cull_found_ratio(self) -> float:
        """
        A recent point is culled when found/visible falls below this (ORB-SLAM: 0.25) ...
        """
    @cull_found_ratio.setter
    def cull_found_ratio(self, arg1: typing.SupportsFloat | typing.SupportsIndex) -> None: ...
    @property
    def cull_min_observations(self) -> int:
        """
        ... or when, two keyframes after its creation, fewer keyframes observe it.
        """
    @cull_min_observations.setter
    def cull_min_observations(self, arg1: typing.SupportsInt | typing.SupportsIndex) -> None: ...
    @property
    def depth_check_max_fraction(self) -> float:
        """
        Largest fraction of depth-disagreeing inliers accepted.
        """
    @depth_check_max_fraction.setter
    def depth_check_max_fraction(
        self, arg1: typing.SupportsFloat | typing.SupportsIndex
    ) -> None: ...
    @property
    def depth_check_tolerance(self) -> float:
        """
        Relative depth error beyond which an inlier disagrees with its depth.
        """
    @depth_check_tolerance.setter
    def depth_check_tolerance(self, arg1: typing.SupportsFloat | typing.SupportsIndex) -> None: ...
    @property
    def fps(self) -> float:
        """
        Frame rate; a keyframe is forced after this many frames (ORB-SLAM's mMaxFrames).
        """
    @fps.setter
    def fps(self, arg1: typing.SupportsFloat | typing.SupportsIndex) -> None: ...
    @property
    def fuse_points(self) -> bool:
        """
        Fuse new keyframes' points with their neighbours' (ORB-SLAM's SearchInNeighbors).
        """
    @fuse_points.setter
    def fuse_points(self, arg1: bool) -> None: ...
    @property
    def ini_fast(self) -> int:
        """
        FAST threshold tried first.
        """
    @ini_fast.setter
    def ini_fast(self, arg1: typing.SupportsInt | typing.SupportsIndex) -> None: ...
    @property
    def init_min_depth_features(self) -> int:
        """
        Keypoints with depth needed to make the first map from one frame.
        """
    @init_min_depth_features.setter
    def init_min_depth_features(self, arg1: typing.SupportsInt | typing.SupportsIndex) -> None: ...
    @property
    def keyframe_min_frames(self) -> int:
        """
        Least frames between keyframes (with depth).
        """
    @keyframe_min_frames.setter
    def keyframe_min_frames(self, arg1: typing.SupportsInt | typing.SupportsIndex) -> None: ...
    @property
    def keyframe_min_frames_mono(self) -> int:
        """
        Least frames between keyframes (mono).
        """
    @keyframe_min_frames_mono.setter
    def keyframe_min_frames_mono(self, arg1: typing.SupportsInt | typing.SupportsIndex) -> None: ...
    @property
    def keyframe_min_new_points(self) -> int:
        """
        New points per keyframe from depth: every close one, at least this many (ORB-SLAM: 100).
        """
    @keyframe_min_new_points.setter
    def keyframe_min_new_points(self, arg1: typing.SupportsInt | typing.SupportsIndex) -> None: ...
    @property
    def keyframe_ratio(self) -> float:
        """
        Tracked points vs the reference keyframe's below which a keyframe is made (ORB-SLAM: 0.75 with depth).
        """
    @keyframe_ratio.setter
    def keyframe_ratio(self, arg1: typing.SupportsFloat | typing.SupportsIndex) -> None: ...
    @property
    def keyframe_ratio_mono(self) -> float:
        """
        The same in mono mode (ORB-SLAM: 0.9).
        """
    @keyframe_ratio_mono.setter
    def keyframe_ratio_mono(self, arg1: typing.SupportsFloat | typing.SupportsIndex) -> None: ...
    @property
    def keyframe_redundancy(self) -> float:
        """
        A keyframe is culled when this fraction of its points is seen by >= 3 other keyframes at the same or a finer scale (ORB-SLAM: 0.9; > 1: never).
        """
    @keyframe_redundancy.setter
    def keyframe_redundancy(self, arg1: typing.SupportsFloat | typing.SupportsIndex) -> None: ...
    @property
    def keyframe_urgent_ratio_mono(self) -> float:
        """
        Mono: a keyframe regardless of the spacing below this tracked fraction.
        """
    @keyframe_urgent_ratio_mono.setter
    def keyframe_urgent_ratio_mono(
        self, arg1: typing.SupportsFloat | typing.SupportsIndex
    ) -> None: ...
    @property
    def local_map_neighbours(self) -> int:
        """
        Neighbour keyframes taken from each keyframe of the tracking local map (ORB-SLAM: 10).
        """
    @local_map_neighbours.setter
    def local_map_neighbours(self, arg1: typing.SupportsInt | typing.SupportsIndex) -> None: ...
    @property
    def local_search_radius(self) -> float:
        """
        Local-map search radius factor (ORB-SLAM's th: 3 for RGB-D).
        """
    @local_search_radius.setter
    def local_search_radius(self, arg1: typing.SupportsFloat | typing.SupportsIndex) -> None: ...
    @property
    def mapping(self) -> str:
        """
        'inline' (default: a keyframe's local mapping runs inside its step, deterministic) or 'thread' (on its own thread as ORB-SLAM3's LocalMapping: a step never waits for a local BA, a newer keyframe interrupts a running one; results depend on timing).
        """
    @mapping.setter
    def mapping(self, arg1: str) -> None: ...
    @property
    def mask_margin_px(self) -> int:
        """
        Dilation (px) of masks (or boxes) when labelling keypoints.
        """
    @mask_margin_px.setter
    def mask_margin_px(self, arg1: typing.SupportsInt | typing.SupportsIndex) -> None: ...
    @property
    def max_depth(self) -> float:
        """
        Depths > this (m) are none.
        """
    @max_depth.setter
    def max_depth(self, arg1: typing.SupportsFloat | typing.SupportsIndex) -> None: ...
    @property
    def max_fixed_keyframes_ba(self) -> int:
        """
        Fixed keyframes in local BA, those seeing most local points first (< 0: twice the free ones).
        """
    @max_fixed_keyframes_ba.setter
    def max_fixed_keyframes_ba(self, arg1: typing.SupportsInt | typing.SupportsIndex) -> None: ...
    @property
    def max_keyframes(self) -> int:
        """
        Bounded map: most keyframes kept, the oldest outside the local window erased first (0: unlimited; else >= max_local_keyframes_ba).
        """
    @max_keyframes.setter
    def max_keyframes(self, arg1: typing.SupportsInt | typing.SupportsIndex) -> None: ...
    @property
    def max_local_keyframes_ba(self) -> int:
        """
        Keyframes optimised in local BA: the new one and its best covisible neighbours.
        """
    @max_local_keyframes_ba.setter
    def max_local_keyframes_ba(self, arg1: typing.SupportsInt | typing.SupportsIndex) -> None: ...
    @property
    def max_local_keyframes_tracking(self) -> int:
        """
        Largest number of keyframes in the tracking local map (ORB-SLAM: 80).
        """
    @max_local_keyframes_tracking.setter
    def max_local_keyframes_tracking(
        self, arg1: typing.SupportsInt | typing.SupportsIndex
    ) -> None: ...
    @property
    def min_depth(self) -> float:
        """
        Depths <= this (m) are none.
        """
    @min_depth.setter
    def min_depth(self, arg1: typing.SupportsFloat | typing.SupportsIndex) -> None: ...
    @property
    def min_detection_score(self) -> float:
        """
        motslam mode: detections below this score are dropped before SORT (the paper: 0.9).
        """
    @min_detection_score.setter
    def min_detection_score(self, arg1: typing.SupportsFloat | typing.SupportsIndex) -> None: ...
    @property
    def min_fast(self) -> int:
        """
        FAST threshold of a cell where ini_fast finds nothing.
        """
    @min_fast.setter
    def min_fast(self, arg1: typing.SupportsInt | typing.SupportsIndex) -> None: ...
    @property
    def min_pose_inliers(self) -> int:
        """
        Inliers the motion-model or reference-keyframe pose needs.
        """
    @min_pose_inliers.setter
    def min_pose_inliers(self, arg1: typing.SupportsInt | typing.SupportsIndex) -> None: ...
    @property
    def min_tracked_inliers(self) -> int:
        """
        Inliers after the local-map search for the frame to be tracked (ORB-SLAM: 30).
        """
    @min_tracked_inliers.setter
    def min_tracked_inliers(self, arg1: typing.SupportsInt | typing.SupportsIndex) -> None: ...
    @property
    def missed_track_frames(self) -> int:
        """
        A confirmed track missed for at most this many frames labels the keypoints in its predicted box.
        """
    @missed_track_frames.setter
    def missed_track_frames(self, arg1: typing.SupportsInt | typing.SupportsIndex) -> None: ...
    @property
    def mode(self) -> str:
        """
        'motslam' (default), 'rgbd' (every point from depth) or 'mono' (no depth).
        """
    @mode.setter
    def mode(self, arg1: str) -> None: ...
    @property
    def mono_init_min_matches(self) -> int:
        """
        Two-view initialisation: matches needed to keep the reference frame (ORB-SLAM: 100).
        """
    @mono_init_min_matches.setter
    def mono_init_min_matches(self, arg1: typing.SupportsInt | typing.SupportsIndex) -> None: ...
    @property
    def mono_init_min_points(self) -> int:
        """
        Two-view initialisation: points shared after the global BA, else undone (ORB-SLAM: 50).
        """
    @mono_init_min_points.setter
    def mono_init_min_points(self, arg1: typing.SupportsInt | typing.SupportsIndex) -> None: ...
    @property
    def motion_min_matches(self) -> int:
        """
        Matches below which the motion-model search radius is doubled.
        """
    @motion_min_matches.setter
    def motion_min_matches(self, arg1: typing.SupportsInt | typing.SupportsIndex) -> None: ...
    @property
    def motion_search_radius(self) -> float:
        """
        Motion-model search radius (level-0 px, doubled once when too few matches; ORB-SLAM: 7 with depth).
        """
    @motion_search_radius.setter
    def motion_search_radius(self, arg1: typing.SupportsFloat | typing.SupportsIndex) -> None: ...
    @property
    def motion_search_radius_mono(self) -> float:
        """
        The motion-model search radius in mono mode (ORB-SLAM: 15).
        """
    @motion_search_radius_mono.setter
    def motion_search_radius_mono(
        self, arg1: typing.SupportsFloat | typing.SupportsIndex
    ) -> None: ...
    @property
    def n_features(self) -> int:
        """
        ORB keypoints per frame.
        """
    @n_features.setter
    def n_features(self, arg1: typing.SupportsInt | typing.SupportsIndex) -> None: ...
    @property
    def n_levels(self) -> int:
        """
        ORB pyramid levels.
        """
    @n_levels.setter
    def n_levels(self, arg1: typing.SupportsInt | typing.SupportsIndex) -> None: ...
    @property
    def object_ba(self) -> bool:
        """
        Object local bundle adjustment on each keyframe (e_bg + e_fg).
        """
    @object_ba.setter
    def object_ba(self, arg1: bool) -> None: ...
    @property
    def object_ba_detection_prior(self) -> bool:
        """
        Ablation: a prior tying keyframe object poses to their 3D detections.
        """
    @object_ba_detection_prior.setter
    def object_ba_detection_prior(self, arg1: bool) -> None: ...
    @property
    def object_ba_max_keyframes(self) -> int:
        """
        Newest keyframes per object in the object BA's foreground set F'.
        """
    @object_ba_max_keyframes.setter
    def object_ba_max_keyframes(self, arg1: typing.SupportsInt | typing.SupportsIndex) -> None: ...
    @property
    def object_ba_smoothness_prior(self) -> bool:
        """
        Ablation: a constant-velocity prior on consecutive keyframe object poses.
        """
    @object_ba_smoothness_prior.setter
    def object_ba_smoothness_prior(self, arg1: bool) -> None: ...
    @property
    def object_box_margin(self) -> float:
        """
        Lifted points must lie in the object's 3D box grown by this (m) per side.
        """
    @object_box_margin.setter
    def object_box_margin(self, arg1: typing.SupportsFloat | typing.SupportsIndex) -> None: ...
    @property
    def object_depth_edge_radius_px(self) -> int:
        """
        Half size r (px) of that (2r+1)^2 depth window.
        """
    @object_depth_edge_radius_px.setter
    def object_depth_edge_radius_px(
        self, arg1: typing.SupportsInt | typing.SupportsIndex
    ) -> None: ...
    @property
    def object_depth_edge_ratio(self) -> float:
        """
        A foreground keypoint is lifted only when every valid depth of its window is within this fraction of its own depth.
        """
    @object_depth_edge_ratio.setter
    def object_depth_edge_ratio(
        self, arg1: typing.SupportsFloat | typing.SupportsIndex
    ) -> None: ...
    @property
    def object_detection_depth_sigma(self) -> float:
        """
        Sd of a 3D detection's centre along the ray, fraction of its range (0.05 monocular, about 0.02 LiDAR); a fifth of it across the ray.
        """
    @object_detection_depth_sigma.setter
    def object_detection_depth_sigma(
        self, arg1: typing.SupportsFloat | typing.SupportsIndex
    ) -> None: ...
    @property
    def object_min_points_pose(self) -> int:
        """
        Matched foreground points needed for a point-based object pose.
        """
    @object_min_points_pose.setter
    def object_min_points_pose(self, arg1: typing.SupportsInt | typing.SupportsIndex) -> None: ...
    @property
    def object_output_fusion(self) -> bool:
        """
        Report a point-posed object's centre fused with the frame's 3D detection by their uncertainties (the points' pose otherwise).
        """
    @object_output_fusion.setter
    def object_output_fusion(self, arg1: bool) -> None: ...
    @property
    def object_prior_sigma_rotation(self) -> float:
        """
        Sigma (rad) of the detection prior's rotation.
        """
    @object_prior_sigma_rotation.setter
    def object_prior_sigma_rotation(
        self, arg1: typing.SupportsFloat | typing.SupportsIndex
    ) -> None: ...
    @property
    def object_prior_sigma_translation(self) -> float:
        """
        Sigma (m) of the detection prior's translation.
        """
    @object_prior_sigma_translation.setter
    def object_prior_sigma_translation(
        self, arg1: typing.SupportsFloat | typing.SupportsIndex
    ) -> None: ...
    @property
    def object_search_radius_px(self) -> float:
        """
        Projection-search radius of object points (px, times the keypoint's scale).
        """
    @object_search_radius_px.setter
    def object_search_radius_px(
        self, arg1: typing.SupportsFloat | typing.SupportsIndex
    ) -> None: ...
    @property
    def object_smoothness_sigma_rotation(self) -> float:
        """
        Sigma (rad) of the smoothness prior's rotation.
        """
    @object_smoothness_sigma_rotation.setter
    def object_smoothness_sigma_rotation(
        self, arg1: typing.SupportsFloat | typing.SupportsIndex
    ) -> None: ...
    @property
    def object_smoothness_sigma_translation(self) -> float:
        """
        Sigma (m) of the smoothness prior's translation.
        """
    @object_smoothness_sigma_translation.setter
    def object_smoothness_sigma_translation(
        self, arg1: typing.SupportsFloat | typing.SupportsIndex
    ) -> None: ...
    @property
    def object_standing_fusion_max_speed(self) -> float:
        """
        m/s: an object posed from its 3D detection alone whose detected centres move slower reports their fusion over time (parked cars); <= 0: off.
        """
    @object_standing_fusion_max_speed.setter
    def object_standing_fusion_max_speed(
        self, arg1: typing.SupportsFloat | typing.SupportsIndex
    ) -> None: ...
    @property
    def object_states(self) -> bool:
        """
        motslam mode: estimate each confirmed track's 3D state (pose, size, velocity, foreground points); False: 2D tracks only.
        """
    @object_states.setter
    def object_states(self, arg1: bool) -> None: ...
    @property
    def object_velocity_smoothing(self) -> float:
        """
        Exponential smoothing a of the object velocity: v = a measured + (1-a) v.
        """
    @object_velocity_smoothing.setter
    def object_velocity_smoothing(
        self, arg1: typing.SupportsFloat | typing.SupportsIndex
    ) -> None: ...
    @property
    def pnp_iterations(self) -> int:
        """
        RANSAC iterations of relocalisation's PnP (ORB-SLAM: 300).
        """
    @pnp_iterations.setter
    def pnp_iterations(self, arg1: typing.SupportsInt | typing.SupportsIndex) -> None: ...
    @property
    def pnp_min_inliers(self) -> int:
        """
        Least PnP inliers (ORB-SLAM: 10).
        """
    @pnp_min_inliers.setter
    def pnp_min_inliers(self, arg1: typing.SupportsInt | typing.SupportsIndex) -> None: ...
    @property
    def pnp_reprojection_error(self) -> float:
        """
        Inlier reprojection error of relocalisation's PnP (level-0 px).
        """
    @pnp_reprojection_error.setter
    def pnp_reprojection_error(self, arg1: typing.SupportsFloat | typing.SupportsIndex) -> None: ...
    @property
    def prior_check_ratio(self) -> float:
        """
        Motion-model inliers below this fraction of the last frame's trigger the prior check: the frame is tracked again without the prior (<= 0: off).
        """
    @prior_check_ratio.setter
    def prior_check_ratio(self, arg1: typing.SupportsFloat | typing.SupportsIndex) -> None: ...
    @property
    def reference_min_matches(self) -> int:
        """
        Descriptor matches against the reference keyframe needed to try its pose (ORB-SLAM: 15).
        """
    @reference_min_matches.setter
    def reference_min_matches(self, arg1: typing.SupportsInt | typing.SupportsIndex) -> None: ...
    @property
    def relocalization_keyframes(self) -> int:
        """
        Keyframes tried when relocalising (the reference, then the newest).
        """
    @relocalization_keyframes.setter
    def relocalization_keyframes(self, arg1: typing.SupportsInt | typing.SupportsIndex) -> None: ...
    @property
    def relocalization_margin(self) -> float:
        """
        In the prior check, relocalisation replaces the best hypothesis along the motion only with this many times its score.
        """
    @relocalization_margin.setter
    def relocalization_margin(self, arg1: typing.SupportsFloat | typing.SupportsIndex) -> None: ...
    @property
    def relocalization_max_frames(self) -> int:
        """
        Lost frames before a new map is started at the predicted pose.
        """
    @relocalization_max_frames.setter
    def relocalization_max_frames(
        self, arg1: typing.SupportsInt | typing.SupportsIndex
    ) -> None: ...
    @property
    def relocalization_min_inliers(self) -> int:
        """
        Inliers needed to accept a relocalisation, and in the fps frames after it (ORB-SLAM: 50).
        """
    @relocalization_min_inliers.setter
    def relocalization_min_inliers(
        self, arg1: typing.SupportsInt | typing.SupportsIndex
    ) -> None: ...
    @property
    def relocalization_min_matches(self) -> int:
        """
        Matches a keyframe needs to be tried by relocalisation (ORB-SLAM: 15).
        """
    @relocalization_min_matches.setter
    def relocalization_min_matches(
        self, arg1: typing.SupportsInt | typing.SupportsIndex
    ) -> None: ...
    @property
    def relocalization_ratio(self) -> float:
        """
        Ratio test of relocalisation's brute-force matching (ORB-SLAM: 0.75).
        """
    @relocalization_ratio.setter
    def relocalization_ratio(self, arg1: typing.SupportsFloat | typing.SupportsIndex) -> None: ...
    @property
    def report_missed_frames(self) -> int:
        """
        A confirmed track matched at least twice and missed by the detector for at most this many frames is still reported, with its predicted box and its object state (AB3DMOT reports its tracks for max_age - 1 missed frames); 0: matched tracks only (the paper).
        """
    @report_missed_frames.setter
    def report_missed_frames(self, arg1: typing.SupportsInt | typing.SupportsIndex) -> None: ...
    @property
    def report_tentative_objects(self) -> bool:
        """
        Also report tentative (not yet confirmed) tracks in out.objects, posed from their detection.
        """
    @report_tentative_objects.setter
    def report_tentative_objects(self, arg1: bool) -> None: ...
    @property
    def scale_factor(self) -> float:
        """
        ORB pyramid scale step.
        """
    @scale_factor.setter
    def scale_factor(self, arg1: typing.SupportsFloat | typing.SupportsIndex) -> None: ...
    @property
    def sort(self) -> SortConfig:
        """
        motslam mode: SortConfig of the 2D multi-object tracker.
        """
    @sort.setter
    def sort(self, arg0: SortConfig) -> None: ...
    @property
    def sort_low_score(self) -> float:
        """
        association sort2d: detections from this score up to min_detection_score may extend tracks the first stage left unmatched (ByteTrack's second stage) but never start one; >= min_detection_score: off (the paper).
        """
    @sort_low_score.setter
    def sort_low_score(self, arg1: typing.SupportsFloat | typing.SupportsIndex) -> None: ...
    @property
    def static_object_max_speed(self) -> float:
        """
        motslam mode: an object whose world centre moves slower than max(this, static_object_speed_ratio * camera speed) (m/s) over the window is static and its keypoints return to the camera tracking and the background map (parked cars); <= 0 (the default for now) switches this off.
        """
    @static_object_max_speed.setter
    def static_object_max_speed(
        self, arg1: typing.SupportsFloat | typing.SupportsIndex
    ) -> None: ...
    @property
    def static_object_min_samples(self) -> int:
        """
        Positions (spanning half the window) needed before an object can be found static.
        """
    @static_object_min_samples.setter
    def static_object_min_samples(
        self, arg1: typing.SupportsInt | typing.SupportsIndex
    ) -> None: ...
    @property
    def static_object_speed_ratio(self) -> float:
        """
        Static bound relative to the camera's speed: the depth map's scale error makes a static object seem to move by a few per cent of it.
        """
    @static_object_speed_ratio.setter
    def static_object_speed_ratio(
        self, arg1: typing.SupportsFloat | typing.SupportsIndex
    ) -> None: ...
    @property
    def static_object_window(self) -> float:
        """
        Seconds of object positions behind the static test (least-squares slope).
        """
    @static_object_window.setter
    def static_object_window(self, arg1: typing.SupportsFloat | typing.SupportsIndex) -> None: ...
    @property
    def virtual_baseline(self) -> float:
        """
        Virtual stereo baseline (m) of the depth residual in local BA; <= 0 leaves depth out.
        """
    @virtual_baseline.setter
    def virtual_baseline(self, arg1: typing.SupportsFloat | typing.SupportsIndex) -> None: ...
    @property
    def world3d_giou_threshold(self) -> float:
        """
        association world3d: 3D pairs with GIoU below this are not matched.
        """
    @world3d_giou_threshold.setter
    def world3d_giou_threshold(self, arg1: typing.SupportsFloat | typing.SupportsIndex) -> None: ...
    @property
    def world3d_iou_threshold(self) -> float:
        """
        association world3d: 2D pairs (a detection or track without a 3D box) with IoU below this are not matched.
        """
    @world3d_iou_threshold.setter
    def world3d_iou_threshold(self, arg1: typing.SupportsFloat | typing.SupportsIndex) -> None: ...
    @property
    def world3d_low_score(self) -> float:
        """
        association world3d: detections from this score up to min_detection_score may extend unmatched tracks (a second stage) but never start one; >= min_detection_score: off.
        """
    @world3d_low_score.setter
    def world3d_low_score(self, arg1: typing.SupportsFloat | typing.SupportsIndex) -> None: ...
    @property
    def world3d_max_age(self) -> int:
        """
        association world3d: a track unseen for more frames than this is erased.
        """
    @world3d_max_age.setter
    def world3d_max_age(self, arg1: typing.SupportsInt | typing.SupportsIndex) -> None: ...
    @property
    def world3d_max_distance(self) -> float:
        """
        association world3d: 3D pairs with centres further apart (m) are not matched.
        """
    @world3d_max_distance.setter
    def world3d_max_distance(self, arg1: typing.SupportsFloat | typing.SupportsIndex) -> None: ...
    @property
    def world3d_min_hits(self) -> int:
        """
        association world3d: matches in a row (after the creating detection) before confirmation.
        """
    @world3d_min_hits.setter
    def world3d_min_hits(self, arg1: typing.SupportsInt | typing.SupportsIndex) -> None: ...
    @property
    def world3d_state_feedback(self) -> bool:
        """
        association world3d: a track's 3D filter also fuses its object's velocity (zero for a standing-fused object), and its pose from points or the object BA when the frame has no 3D box for the track.
        """
    @world3d_state_feedback.setter
    def world3d_state_feedback(self, arg1: bool) -> None: ...

class TrackedObject:
    """
    A confirmed SORT track matched to a detection of the frame.
    """
    def __repr__(self) -> str: ...
    @property
    def T_wo(self) -> numpy.typing.NDArray[numpy.float64]:
        """
        (4, 4) float64 object -> world (identity when has_pose is False); the object frame is the 3D box's (geometric centre, x along the length, y down).
        """
    @property
    def box(self) -> numpy.typing.NDArray[numpy.float64]:
        """
        (4,) float64 x1 y1 x2 y2 (px), the Kalman filter's box.
        """
    @property
    def confirmed(self) -> bool:
        """
        False for a tentative track (Config.report_tentative_objects), posed from its detection.
        """
    @property
    def detection_index(self) -> int:
        """
        Index of the matched detection in the step's input; -1 for a track reported while missed (Config.report_missed_frames).
        """
    @property
    def dims(self) -> numpy.typing.NDArray[numpy.float64]:
        """
        (3,) float64 h, w, l (m): the median of its 3D detections' sizes (zeros before one).
        """
    @property
    def has_pose(self) -> bool:
        """
        The object has a 3D pose (Config.object_states, a 3D box seen so far).
        """
    @property
    def is_static(self) -> bool:
        """
        The object was found static (its world centre still over the last Config.static_object_window s): its keypoints served the camera tracking of this frame.
        """
    @property
    def label(self) -> int:
        """
        Class id (motslam.labels).
        """
    @property
    def num_points(self) -> int:
        """
        Foreground points matched (inliers) in this frame.
        """
    @property
    def pose_source(self) -> str:
        """
        Where T_wo comes from: 'none', 'detection' (the frame's 3D box), 'points' (pose-only optimisation on its foreground points), 'predicted' (constant velocity) or 'optimized' (the object local BA of this keyframe).
        """
    @property
    def score(self) -> float:
        """
        The score of the track's last matched detection.
        """
    @property
    def track_id(self) -> int:
        """
        Stable id, >= 1.
        """
    @property
    def velocity(self) -> numpy.typing.NDArray[numpy.float64]:
        """
        (3,) float64 world-frame linear velocity (m/s).
        """

class StepResult:
    """
    What System.step returns for one frame.
    """
    def __repr__(self) -> str: ...
    @property
    def T_wc(self) -> numpy.typing.NDArray[numpy.float64]:
        """
        (4, 4) float64 camera -> world.
        """
    @property
    def frame_id(self) -> int: ...
    @property
    def is_keyframe(self) -> bool: ...
    @property
    def num_object_keypoints(self) -> int:
        """
        Keypoints on detected objects (static ones included).
        """
    @property
    def num_object_points(self) -> int:
        """
        Foreground points in the object map at the end of the step.
        """
    @property
    def num_static_object_keypoints(self) -> int:
        """
        Of those, keypoints on objects found static (Config.static_object_*): used by the camera tracking and the background map.
        """
    @property
    def num_tracked(self) -> int:
        """
        Inlier map points.
        """
    @property
    def objects(self) -> list[TrackedObject]:
        """
        motslam mode: list of TrackedObject, the confirmed tracks matched in this frame (the tentative ones too with Config.report_tentative_objects, the missed ones with Config.report_missed_frames; increasing track_id); empty in other modes.
        """
    @property
    def timings(self) -> dict[str, float]:
        """
        Milliseconds per stage of this step (wall clock): 'conversion' (the binding's numpy to engine copy), 'validation', 'extraction' (ORB), 'mot' (SORT and keypoint labels), 'map_wait' (for the map lock, which the mapping thread holds outside its solves; ~0 inline), 'tracking' (camera), 'objects', 'mapping' (local mapping and the local BA with the object BA, keyframes only; with the mapping thread, the hand-over) and 'total' (the engine's step, conversion excluded).
        """
    @property
    def tracking_state(self) -> str:
        """
        'initializing' (no map yet), 'ok' (tracked), 'lost' (failed; the pose is the constant-velocity prediction), 'relocalized' (tracked again after lost frames, or by relocalisation), 'new_map' (a new map started here, anchored at the predicted pose).
        """

class System:
    """
    The SLAM engine (docs/design.md section 3). With Config.mapping 'inline' (default) synchronous
    and deterministic: a keyframe's local mapping runs inside the step that made it. With 'thread'
    it runs on its own thread; trajectory(), map_points(), save() and the other readers wait for it
    to go idle, and deleting the System stops it (a running local BA is aborted).
    """
    @staticmethod
    def load(path: str) -> System:
        """
        A new System from a file written by save(): it continues exactly as the saved one would have. ValueError naming the file and the fault (not a motslam map file, a format version this build does not read, truncated, checksum mismatch); OSError (FileNotFoundError, ...) when it cannot be read.
        """
    def __init__(self, config: Config) -> None: ...
    def keyframe_frame_ids(self) -> numpy.typing.NDArray[numpy.int64]:
        """
        (K,) int64 frame ids the keyframes were made from.
        """
    def keyframe_ids(self) -> numpy.typing.NDArray[numpy.int64]:
        """
        (K,) int64 ids of the map's keyframes.
        """
    def last_mapping_stats(self) -> dict:
        """
        What the last keyframe's local mapping did (counts, BA seconds).
        """
    def last_timestamp(self) -> float | None:
        """
        Timestamp of the last frame stepped, or None before the first.
        """
    def map_points(self) -> numpy.typing.NDArray[numpy.float64]:
        """
        (M, 3) world positions of the map points.
        """
    def mapping_thread_stats(self) -> dict:
        """
        Config.mapping 'thread': totals of the mapping thread so far: keyframes processed, local BAs stopped by a newer keyframe (aborted_bas), keyframes whose fusion, BA and culling were skipped as newer ones waited (skipped_bas), keyframes dropped by a new map (discarded), the most keyframes queued at once, and the wall time (s) of each keyframe's local mapping. All zero inline.
        """
    def save(self, path: str) -> None:
        """
        Writes the whole state (config, map, tracking, objects, trajectory) to `path` in the versioned motslam format (through a temporary file renamed over `path`); safe between steps from any thread. OSError when it cannot be written.
        """
    def step(
        self,
        image: typing.Any,
        depth: typing.Any = None,
        timestamp: typing.SupportsFloat | typing.SupportsIndex = 0.0,
        boxes: typing.Any = None,
        scores: typing.Any = None,
        labels: typing.Any = None,
        masks: typing.Any = None,
        boxes3d: typing.Any = None,
    ) -> StepResult:
        """
        Tracks one frame. image: (H, W) or (H, W, 3) uint8; depth: (H, W) float32 metres (0, NaN,
        inf = none) or None; detections: boxes (N, 4) x1y1x2y2, scores (N,) (default 1), labels (N,)
        class ids (default 1, Car), masks (N, H, W) bool or an (H, W) int map (k + 1 = detection k),
        boxes3d (N, 7) with NaN rows. Arrays are viewed without copies when C-contiguous of the right
        dtype; the GIL is released while the engine runs. Raises ValueError naming the field for bad
        input, or a timestamp not greater than the last frame's (state unchanged).
        """
    def trajectory(self) -> tuple:
        """
        (timestamps (N,), T_wc (N, 4, 4)) of every frame so far, refined by the local BA.
        """
    @property
    def config(self) -> Config: ...
    @property
    def num_keyframes(self) -> int: ...
    @property
    def num_map_points(self) -> int: ...

def box3d_corners(boxes: typing.Any) -> numpy.typing.NDArray[numpy.float64]:
    """
    Corners (N, 8, 3) in the camera frame of KITTI boxes (N, 7) [x, y, z, h, w, l, ry] (location = bottom centre). Devkit order: in the box frame x = l/2 [1,1,-1,-1,1,1,-1,-1], y = [0,0,0,0,-h,-h,-h,-h], z = w/2 [1,-1,-1,1,1,-1,-1,1].
    """

def box3d_to_pose(boxes: typing.Any) -> tuple:
    """
    (T_co (N, 4, 4), dims (N, 3) [h, w, l]) of KITTI boxes (N, 7): the object frame has its origin at the geometric centre, location + (0, -h/2, 0), and axes R_y(ry). Non-finite rows give NaN rows.
    """

def check_frame(
    camera: PinholeCamera,
    image: typing.Any,
    depth: typing.Any = None,
    timestamp: typing.SupportsFloat | typing.SupportsIndex = 0.0,
    boxes: typing.Any = None,
    scores: typing.Any = None,
    labels: typing.Any = None,
    masks: typing.Any = None,
    boxes3d: typing.Any = None,
) -> None:
    """
    The checks System.step runs on a frame (its arguments, for a system of this camera), without a
    system: ValueError "<field>: expected <form>, got <what>" for the first field that breaks the
    step contract. The increasing-timestamp rule needs a system and is not checked here.
    """

def config_fields() -> list:
    """
    The field table of Config, one dict per scalar setting in settings-file order: key (as in
    settings files, 'orb.n_features'), attribute (the path from a Python Config, 'n_features' or
    'sort.max_age'), group ('', 'orb' or 'sort'), type ('bool', 'int' or 'float'), doc, and for
    numbers the range (lo, hi, lo_open, hi_open) and the form error messages give.
    """

def detection_track_ids(
    tracks: collections.abc.Sequence[Track],
    num_detections: typing.SupportsInt | typing.SupportsIndex,
) -> numpy.typing.NDArray[numpy.int32]:
    """
    (K,) int32: per detection the id of the confirmed track matched to or created from it, -1 when none.
    """

def get_num_threads() -> int:
    """
    Threads of the engine's OpenCV (cv::getNumThreads).
    """

def giou_3d(a: typing.Any, b: typing.Any) -> float:
    """
    3D GIoU of two boxes (7,) [x, y, z, yaw, l, w, h] (geometric centre, yaw about the vertical y axis as rot_y, length along the box's x, width along its z, height along y), as AB3DMOT computes it: bird's-eye intersection times height overlap over the union, minus the share of the enclosing volume (convex hull of the corners) outside the union.
    """

def hamming_distance(a: typing.Any, b: typing.Any) -> numpy.typing.NDArray[numpy.int32]:
    """
    (N, M) int32 Hamming distances between the rows of a (N, 32) uint8 and b (M, 32) uint8.
    """

def iou_3d(a: typing.Any, b: typing.Any) -> float:
    """
    3D IoU of two boxes (7,) as giou_3d takes them.
    """

def label_keypoints(
    keypoints: typing.Any,
    instance_map: typing.Any,
    detection_track_ids: typing.Any,
    margin_px: typing.SupportsInt | typing.SupportsIndex = 0,
) -> numpy.typing.NDArray[numpy.int32]:
    """
    Object label per keypoint (N,) int32: 0 background, the track id on a confirmed
    object, -1 on a detected object without a confirmed track. keypoints (N, 2) [u, v] (on pixel
    (round(u), round(v))); instance_map (H, W) integers, k + 1 on detection k, 0 none;
    detection_track_ids (K,) a track id > 0 or -1 per detection; masks dilated by a disc of
    radius margin_px (a keypoint off every mask takes the nearest one within the margin).
    """

def label_keypoints_in_boxes(
    keypoints: typing.Any,
    boxes: typing.Any,
    detection_track_ids: typing.Any,
    margin_px: typing.SupportsFloat | typing.SupportsIndex = 0.0,
) -> numpy.typing.NDArray[numpy.int32]:
    """
    As label_keypoints with boxes (K, 4) x1 y1 x2 y2 grown by margin_px for masks; a keypoint inside several boxes takes the smallest.
    """

def linear_assignment(cost: typing.Any) -> tuple:
    """
    Minimum-cost assignment of the rows of cost (N, M) to its columns (Hungarian
    algorithm). Returns (rows, cols), int64 arrays of the pairs in increasing row order. +inf
    marks a forbidden pair: the result has the most pairs avoiding them, then the least cost (a
    finite matrix gives min(N, M) pairs, scipy.optimize.linear_sum_assignment's optimum). Raises
    ValueError for NaN or -inf entries or a non-2D cost.
    """

def match_descriptors(
    descriptors1: typing.Any,
    descriptors2: typing.Any,
    angles1: typing.Any = None,
    angles2: typing.Any = None,
    max_distance: typing.SupportsInt | typing.SupportsIndex = 50,
    ratio: typing.SupportsFloat | typing.SupportsIndex = 0.8,
) -> numpy.typing.NDArray[numpy.int32]:
    """
    Brute-force matching of descriptors1 (N1, 32) against descriptors2 (N2, 32): nearest neighbour with distance <= max_distance and best < ratio * second best, each row of descriptors2 used once; with angles1/angles2 (degrees) also ORB-SLAM's rotation-consistency check (30 bins). Returns (K, 3) int32 rows [index1, index2, distance].
    """

def object_classes() -> dict:
    """
    {class id: KITTI type name} of the classes a detection may carry (0 is the background).
    """

def octave_inv_sigma2(
    octave: typing.SupportsInt | typing.SupportsIndex,
    scale_factor: typing.SupportsFloat | typing.SupportsIndex = 1.2,
) -> float:
    """
    1 / sigma^2 of a keypoint of pyramid level `octave`, sigma = scale_factor^octave.
    """

def optimize_pose(
    camera: PinholeCamera,
    T_cw_init: SE3,
    uv: typing.Any,
    points_w: typing.Any,
    inv_sigma2: typing.Any = None,
    *,
    passes: typing.SupportsInt | typing.SupportsIndex = 4,
    iterations_per_pass: typing.SupportsInt | typing.SupportsIndex = 10,
    chi2_threshold: typing.SupportsFloat | typing.SupportsIndex = 5.991,
    huber_delta: typing.SupportsFloat | typing.SupportsIndex = 2.447651937,
    robust_passes: typing.SupportsInt | typing.SupportsIndex = 3,
    reset_each_pass: bool = True,
    min_inliers: typing.SupportsInt | typing.SupportsIndex = 10,
    use_ceres: bool = False,
) -> PoseOptimizationResult:
    """
    ORB-SLAM's pose-only optimisation: T_cw (world -> camera) from pixels uv (N, 2) of world points points_w (N, 3), weights inv_sigma2 (N,) = 1/sigma^2 of each keypoint's pyramid level (default 1). Huber loss (delta sqrt(5.991)) in the first robust_passes passes; after each pass correspondences with chi2 > chi2_threshold are outliers for the next (re-tested every pass). Each pass is a dense 6-dof Levenberg-Marquardt, or Ceres' with use_ceres=True (the same step rules and minimum, slower). Runs without the GIL.
    """

def pose_to_box3d(T_co: typing.Any, dims: typing.Any) -> numpy.typing.NDArray[numpy.float64]:
    """
    KITTI boxes (N, 7) from object poses T_co (N, 4, 4) and dims (N, 3) [h, w, l]; ry is the heading of the object's x axis in the camera's x-z plane, wrapped to (-pi, pi]. Raises ValueError naming the row when a rotation is not a rotation.
    """

def project_box3d(
    boxes: typing.Any,
    camera: PinholeCamera,
    near_z: typing.SupportsFloat | typing.SupportsIndex = 0.1,
) -> numpy.typing.NDArray[numpy.float64]:
    """
    2D boxes (N, 4) [x1, y1, x2, y2] of the images of KITTI boxes (N, 7): the solid is clipped at z = near_z, its vertices projected, their bounds clipped to [0, width] x [0, height]. NaN rows when nothing is visible.
    """

def set_num_threads(n: typing.SupportsInt | typing.SupportsIndex) -> None:
    """
    Threads of the engine's OpenCV and of its ORB extraction, which spreads the pyramid levels over up to n threads (cv::setNumThreads; 0 = sequential). The rest of the engine's work and Ceres run single-threaded, and results do not depend on it.
    """

def world_box(box_c: typing.Any, T_wc: SE3) -> numpy.typing.NDArray[numpy.float64]:
    """
    A camera-frame KITTI box (7,) [x, y, z, h, w, l, ry] as the world box (7,) [x, y, z, yaw, l, w, h] (geometric centre) under the camera -> world pose T_wc.
    """

ORB_TH_HIGH: int = 100
ORB_TH_LOW: int = 50
__version__: str = "0.1.0"
