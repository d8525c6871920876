"""Config.check (through validate_config): every numeric setting of Config is in the engine's
field table with a range; settings out of range, and rules between settings, are named."""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any

import pytest

from motslam import _core
from motslam.validation import validate_config

FIELDS = _core.config_fields()
NUMERIC = [f for f in FIELDS if f["type"] != "bool"]


def _numeric_settings(obj: object) -> set[str]:
    names = set()
    for name in dir(obj):
        if name.startswith("_"):
            continue
        value = getattr(obj, name)
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            names.add(name)
    return names


def test_every_numeric_setting_is_in_the_field_table() -> None:
    config = _core.Config()
    attributes = {f["attribute"] for f in NUMERIC}
    bound = _numeric_settings(config) | {f"sort.{n}" for n in _numeric_settings(config.sort)}
    assert bound == attributes
    keys = [f["key"] for f in FIELDS]
    assert len(keys) == len(set(keys))


def _set(config: Any, attribute: str, value: float) -> None:
    if attribute.startswith("sort."):
        sort = config.sort
        setattr(sort, attribute.removeprefix("sort."), value)
        config.sort = sort
    else:
        setattr(config, attribute, value)


def _outside(field: dict[str, Any]) -> list[float]:
    """Values just outside the field's range (NaN and inf for every real)."""
    integer = field["type"] == "int"
    step = 1 if integer else 1e-9
    out: list[float] = [] if integer else [math.nan, math.inf, -math.inf]
    if math.isfinite(field["lo"]):
        out.append(field["lo"] if field["lo_open"] else field["lo"] - step)
    if math.isfinite(field["hi"]):
        out.append(field["hi"] if field["hi_open"] else field["hi"] + step)
    return [int(v) if integer else v for v in out]


@pytest.mark.parametrize("field", NUMERIC, ids=[f["key"] for f in NUMERIC])
def test_every_range_is_enforced_at_its_bounds(field: dict[str, Any]) -> None:
    name = field["attribute"]
    for value in _outside(field):
        config = _core.Config()
        _set(config, name, value)
        expected = re.escape(f"Config.{name}: expected {field['expected']}, got")
        with pytest.raises(ValueError, match=f"^{expected}"):
            config.check()
    # The bounds themselves, when closed, are inside (with min_fast <= ini_fast kept).
    for bound, is_open in ((field["lo"], field["lo_open"]), (field["hi"], field["hi_open"])):
        if math.isfinite(bound) and not is_open:
            config = _core.Config(ini_fast=255, min_fast=1)
            _set(config, name, int(bound) if field["type"] == "int" else bound)
            config.check()


def test_defaults_and_a_small_camera_are_valid() -> None:
    validate_config(_core.Config())
    validate_config(
        _core.Config(camera=_core.PinholeCamera(100.0, 100.0, 50.0, 20.0, 1, 1), mode="mono")
    )
    # Edge values inside the ranges.
    validate_config(
        _core.Config(
            n_features=1,
            n_levels=1,
            ini_fast=255,
            min_fast=255,
            keyframe_ratio=1.0,
            cull_found_ratio=0.0,
            min_depth=0.0,
            virtual_baseline=-1.0,
            ba_iterations_refine=0,
        )
    )


BAD: list[tuple[str, float]] = [
    ("n_features", 0),
    ("n_features", -5),
    ("scale_factor", 1.0),
    ("scale_factor", math.nan),
    ("scale_factor", math.inf),
    ("n_levels", 0),
    ("ini_fast", 0),
    ("ini_fast", 256),
    ("min_fast", 0),
    ("fps", 0.0),
    ("fps", -10.0),
    ("fps", math.nan),
    ("min_depth", -0.1),
    ("max_depth", 0.0),
    ("max_depth", math.inf),
    ("close_depth", 0.0),
    ("init_min_depth_features", 0),
    ("mono_init_min_matches", 0),
    ("mono_init_min_points", 0),
    ("motion_search_radius", 0.0),
    ("motion_search_radius_mono", -1.0),
    ("motion_min_matches", -1),
    ("local_search_radius", math.nan),
    ("min_pose_inliers", 0),
    ("reference_min_matches", 0),
    ("min_tracked_inliers", 0),
    ("max_local_keyframes_tracking", 0),
    ("local_map_neighbours", -1),
    ("keyframe_ratio", 0.0),
    ("keyframe_ratio", 1.01),
    ("keyframe_ratio_mono", math.nan),
    ("close_tracked_min", -1),
    ("close_untracked_min", -1),
    ("keyframe_min_new_points", -1),
    ("virtual_baseline", math.nan),
    ("covisibility_min_weight", 0),
    ("max_local_keyframes_ba", 0),
    ("ba_iterations_robust", -1),
    ("ba_iterations_refine", -1),
    ("ba_function_tolerance", 0.0),
    ("ba_threads", 0),
    ("cull_found_ratio", 1.5),
    ("cull_found_ratio", -0.1),
    ("cull_min_observations", -1),
    ("keyframe_redundancy", 0.0),
    ("max_keyframes", -1),
    ("keyframe_min_frames", -1),
    ("keyframe_min_frames_mono", -2),
    ("keyframe_urgent_ratio_mono", 1.5),
    ("prior_check_ratio", math.nan),
    ("depth_check_tolerance", 0.0),
    ("depth_check_max_fraction", 1.5),
    ("relocalization_margin", -1.0),
    ("relocalization_keyframes", -1),
    ("relocalization_ratio", 0.0),
    ("relocalization_min_matches", 3),
    ("pnp_iterations", 0),
    ("pnp_reprojection_error", math.inf),
    ("pnp_min_inliers", 0),
    ("relocalization_min_inliers", 0),
    ("relocalization_max_frames", -1),
    ("min_detection_score", 1.1),
    ("world3d_giou_threshold", -1.5),
    ("world3d_iou_threshold", 1.5),
    ("world3d_low_score", -0.1),
    ("sort_low_score", 1.5),
    ("world3d_max_distance", 0.0),
    ("world3d_max_age", -1),
    ("world3d_min_hits", -1),
    ("mask_margin_px", -1),
    ("missed_track_frames", -1),
    ("report_missed_frames", -1),
    ("object_depth_edge_ratio", 0.0),
    ("object_depth_edge_radius_px", -1),
    ("object_box_margin", -0.1),
    ("object_search_radius_px", 0.0),
    ("object_min_points_pose", 2),
    ("object_velocity_smoothing", 0.0),
    ("object_velocity_smoothing", 1.5),
    ("object_ba_max_keyframes", 0),
    ("object_prior_sigma_translation", 0.0),
    ("object_prior_sigma_rotation", -1.0),
    ("object_smoothness_sigma_translation", math.inf),
    ("object_smoothness_sigma_rotation", 0.0),
    ("object_detection_depth_sigma", 0.0),
    ("object_standing_fusion_max_speed", math.inf),
    ("static_object_max_speed", math.nan),
    ("static_object_speed_ratio", -0.1),
    ("static_object_window", 0.0),
    ("static_object_min_samples", 1),
]


@pytest.mark.parametrize(("name", "value"), BAD)
def test_bad_settings_raise_naming_them(name: str, value: float) -> None:
    config = _core.Config()
    setattr(config, name, value)
    with pytest.raises(ValueError, match=rf"^Config\.{name}: expected .*, got"):
        validate_config(config)
    with pytest.raises(ValueError, match=rf"^Config\.{name}: expected .*, got"):
        _core.System(config)  # the engine refuses what validate_config refuses


def test_every_setting_has_a_bad_value_above() -> None:
    # max_fixed_keyframes_ba takes any integer (< 0 means twice the free keyframes); the SORT
    # settings are checked through their struct below.
    numeric = {f["attribute"] for f in NUMERIC if f["group"] != "sort"}
    assert {name for name, _ in BAD} == numeric - {"max_fixed_keyframes_ba"}


def test_messages_read_as_python_would_write_them() -> None:
    cases = [
        (_core.Config(fps=-1.0), "Config.fps: expected a number > 0 (Hz), got -1.0"),
        (
            _core.Config(keyframe_ratio=1.01),
            "Config.keyframe_ratio: expected a number in (0, 1], got 1.01",
        ),
        (_core.Config(ini_fast=256), "Config.ini_fast: expected an integer in 1..255, got 256"),
        (
            _core.Config(min_depth=1e-05, max_depth=math.nan),
            "Config.max_depth: expected a number > 0 (m; > min_depth), got nan",
        ),
        (
            _core.Config(object_box_margin=-2e-20),
            "Config.object_box_margin: expected a number >= 0 (m), got -2e-20",
        ),
    ]
    for config, message in cases:
        with pytest.raises(ValueError) as error:
            config.check()
        assert str(error.value) == message


def test_cross_setting_rules() -> None:
    with pytest.raises(ValueError, match=r"^Config\.min_fast: expected an integer <= ini_fast"):
        validate_config(_core.Config(ini_fast=10, min_fast=11))
    with pytest.raises(ValueError, match=r"^Config\.max_depth: expected a number > min_depth"):
        validate_config(_core.Config(min_depth=5.0, max_depth=5.0))
    bound = _core.Config(max_local_keyframes_ba=20, max_keyframes=19)
    with pytest.raises(ValueError, match=r"^Config\.max_keyframes: expected 0 \(unlimited\) or"):
        validate_config(bound)
    bound.max_keyframes = 20  # the window itself, and no bound, are fine
    validate_config(bound)
    bound.max_keyframes = 0
    validate_config(bound)


@pytest.mark.parametrize(
    "args",
    [
        (100.0, 100.0, math.nan, 20.0, 64, 48),
        (100.0, math.inf, 32.0, 20.0, 64, 48),
        (0.0, 100.0, 32.0, 20.0, 64, 48),
        (100.0, 100.0, 32.0, 20.0, 0, 48),
        (100.0, 100.0, 32.0, 20.0, 64, -1),
    ],
)
def test_a_config_cannot_hold_a_bad_camera(args: tuple[float, ...]) -> None:
    """validate_config's camera rule is a second line: PinholeCamera (and its unpickling)
    already refuses these."""
    with pytest.raises(ValueError, match="^PinholeCamera: "):
        _core.PinholeCamera(*args)
    camera = _core.PinholeCamera.__new__(_core.PinholeCamera)
    with pytest.raises(ValueError, match="^PinholeCamera: "):
        camera.__setstate__(args)


def test_the_sort_settings_are_checked() -> None:
    config: Any = _core.Config()
    sort = config.sort
    sort.iou_threshold = 1.5  # SortConfig's constructor refuses it; its attribute does not
    config.sort = sort
    with pytest.raises(
        ValueError, match=r"^Config\.sort\.iou_threshold: expected a number in \[0, 1\], got 1\.5"
    ):
        validate_config(config)


def test_not_a_config() -> None:
    with pytest.raises(ValueError, match="^config: expected a motslam.Config"):
        validate_config({"n_features": 10})  # type: ignore[arg-type]


def _members(header: Path, struct: str) -> set[str]:
    """Names of the bool / int / double data members declared in ``struct`` of a header."""
    text = header.read_text()
    body = re.search(rf"^struct {struct} {{\n(.*?)^}};", text, re.S | re.M)
    assert body is not None, f"struct {struct} not found in {header}"
    return set(re.findall(r"^\s+(?:bool|int|double)\s+(\w+)\s*=", body.group(1), re.M))


def test_every_member_of_config_is_in_the_field_table() -> None:
    """A member added to Config (or OrbConfig, SortConfig) but not to visit_config_fields
    would be missed by the checks, the bindings and the archive alike; this reads the headers,
    so it holds on any compiler."""
    include = Path(__file__).resolve().parents[2] / "cpp" / "include" / "motslam"
    declared = _members(include / "config.h", "Config")
    declared |= {f"orb.{n}" for n in _members(include / "features/orb_extractor.h", "OrbConfig")}
    declared |= {f"sort.{n}" for n in _members(include / "objects/sort_tracker.h", "SortConfig")}
    assert declared == {f["key"] for f in FIELDS}
