"""motslam.config_file: every Config field saved, exact YAML/JSON round trips, strict loading."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

import motslam
from motslam import _core
from motslam.config_file import (
    ORB_FIELDS,
    config_fields,
    config_from_dict,
    config_to_dict,
    load_config,
    save_config,
    settings_from_pairs,
)


def _flat_keys(d: dict[str, Any]) -> set[str]:
    keys = set(d) - {"orb"}
    return keys | set(d.get("orb", {}))


def _changed(name: str, value: Any) -> Any:
    """A value of the same type as ``value`` that differs from it, with awkward digits."""
    if isinstance(value, bool):
        return not value
    if isinstance(value, int):
        return value + 3
    if isinstance(value, float):
        return value * 1.37 + 0.1234567890123
    if isinstance(value, str) and name == "association":
        return "world3d" if value != "world3d" else "sort2d"
    if isinstance(value, str) and name == "mapping":
        return "thread" if value != "thread" else "inline"
    if isinstance(value, str):
        return "rgbd" if value != "rgbd" else "mono"
    if isinstance(value, _core.PinholeCamera):
        return _core.PinholeCamera(700.123456789, 701.5, 300.25, 100.125, 640, 192)
    if _struct_state(value):  # a nested settings struct (SortConfig): change every field
        changed = type(value)()
        for field, field_value in _struct_state(value).items():
            setattr(changed, field, _changed(f"{name}.{field}", field_value))
        return changed
    raise AssertionError(f"Config.{name}: no test value for type {type(value).__name__}")


def _struct_state(value: Any) -> dict[str, Any]:
    """The property values of a bound settings struct (empty for anything else)."""
    if isinstance(value, (bool, int, float, str, _core.PinholeCamera)):
        return {}
    return {
        n: getattr(value, n)
        for n, v in vars(type(value)).items()
        if isinstance(v, property) and not n.startswith("_")
    }


def _all_changed() -> _core.Config:
    cfg = motslam.Config()
    for name in config_fields():
        if name in ("mode", "association", "mapping") or not isinstance(getattr(cfg, name), str):
            setattr(cfg, name, _changed(name, getattr(cfg, name)))
    return cfg


def _assert_same(a: _core.Config, b: _core.Config) -> None:
    for name in config_fields():
        va, vb = getattr(a, name), getattr(b, name)
        if isinstance(va, _core.PinholeCamera):
            assert va.__getstate__() == vb.__getstate__(), name
        elif _struct_state(va):
            assert _struct_state(va) == _struct_state(vb), name
        else:
            assert va == vb and type(va) is type(vb), name


def test_every_field_of_the_binding_is_in_the_dict() -> None:
    fields = config_fields()
    # the introspection sees the binding's properties, not a list kept here
    bound = {n for n, v in vars(_core.Config).items() if isinstance(v, property)}
    assert set(fields) == bound
    assert len(fields) >= 30
    d = config_to_dict(motslam.Config())
    assert _flat_keys(d) == set(fields)
    assert set(d["orb"]) == set(ORB_FIELDS) & set(fields)
    assert set(d["camera"]) == {"fx", "fy", "cx", "cy", "width", "height"}


@pytest.mark.parametrize("suffix", [".yaml", ".json", ".yml"])
def test_round_trip_is_exact_for_every_field(tmp_path: Path, suffix: str) -> None:
    cfg = _all_changed()
    default = motslam.Config()
    # every field really differs from its default, so the test sees a lost field
    for name in config_fields():
        if isinstance(getattr(cfg, name), _core.PinholeCamera):
            assert cfg.camera.__getstate__() != default.camera.__getstate__()
        elif _struct_state(getattr(cfg, name)):
            mine, theirs = _struct_state(getattr(cfg, name)), _struct_state(getattr(default, name))
            assert all(mine[k] != theirs[k] for k in mine), name
        else:
            assert getattr(cfg, name) != getattr(default, name), name
    path = save_config(tmp_path / f"cfg{suffix}", cfg)
    _assert_same(load_config(path), cfg)
    _assert_same(config_from_dict(config_to_dict(cfg)), cfg)


def test_yaml_is_commented_and_partial_files_keep_defaults(tmp_path: Path) -> None:
    path = save_config(tmp_path / "c.yaml", motslam.Config())
    assert "# Frame rate" in path.read_text()
    part = tmp_path / "part.yaml"
    part.write_text("mode: mono\norb:\n  n_features: 1000\nfps: 20\n")
    cfg = load_config(part)
    assert (cfg.mode, cfg.n_features, cfg.fps) == ("mono", 1000, 20.0)
    assert cfg.max_depth == motslam.Config().max_depth
    # flat ORB keys are accepted too
    assert config_from_dict({"n_levels": 4}).n_levels == 4


def test_unknown_keys_are_named() -> None:
    with pytest.raises(ValueError, match="frames_per_second") as err:
        config_from_dict({"frames_per_second": 10, "orb": {"nfeatures": 5}})
    assert "orb.nfeatures" in str(err.value)
    with pytest.raises(ValueError, match="camera: unknown keys focal"):
        config_from_dict({"camera": {"focal": 1.0}})


@pytest.mark.parametrize(
    ("d", "message"),
    [
        ({"fps": "ten"}, "fps: expected float, got str"),
        ({"n_levels": 2.5}, "orb.n_levels: expected int, got float"),
        ({"fuse_points": 1}, "fuse_points: expected bool, got int"),
        ({"n_features": True}, "orb.n_features: expected int, got bool"),
        ({"mode": 3}, "mode: expected str, got int"),
        ({"camera": {"fx": 1, "fy": 1, "cx": 0, "cy": 0, "width": 9.5, "height": 9}}, "width"),
        ({"camera": [1, 2]}, "camera: expected a mapping"),
        ({"mode": "stereo"}, "Config.mode"),
    ],
)
def test_wrong_types_name_the_field(d: dict[str, Any], message: str) -> None:
    with pytest.raises(ValueError, match=message):
        config_from_dict(d)


def test_exponents_without_a_dot_are_numbers(tmp_path: Path) -> None:
    """PyYAML reads ``1e-3`` as a string (YAML 1.1); in a settings file or --set it is a float."""
    f = tmp_path / "s.yaml"
    f.write_text("ba_function_tolerance: 1e-3\nmin_depth: 2E-1\n")
    cfg = load_config(f)
    assert cfg.ba_function_tolerance == pytest.approx(1e-3)
    assert cfg.min_depth == pytest.approx(0.2)
    assert config_from_dict(settings_from_pairs(["max_depth=+5e1"])).max_depth == 50.0
    with pytest.raises(ValueError, match="min_depth: expected float, got str '1e'"):
        config_from_dict({"min_depth": "1e"})


def test_bad_files_name_file_and_line(tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("mode: mono\nfps: [1,\n")
    with pytest.raises(ValueError, match=r"bad\.yaml:\d+"):
        load_config(bad)
    badj = tmp_path / "bad.json"
    badj.write_text('{\n "fps": 1,\n}\n')
    with pytest.raises(ValueError, match=r"bad\.json:3"):
        load_config(badj)
    wrong = tmp_path / "w.json"
    wrong.write_text(json.dumps({"fps": "x"}))
    with pytest.raises(ValueError, match=r"w\.json: fps: expected float"):
        load_config(wrong)
    with pytest.raises(ValueError, match="path: expected a .yaml"):
        save_config(tmp_path / "c.toml", motslam.Config())


def test_settings_from_pairs_reads_values_as_yaml() -> None:
    settings = settings_from_pairs(
        ["ba_iterations_refine=0", "sort_low_score=0.3", "fuse_points=true", "mapping=thread"]
    )
    assert settings == {
        "ba_iterations_refine": 0,
        "sort_low_score": 0.3,
        "fuse_points": True,
        "mapping": "thread",
    }
    cfg = config_from_dict(settings)
    assert (cfg.ba_iterations_refine, cfg.sort_low_score, cfg.fuse_points) == (0, 0.3, True)
    assert cfg.mapping == "thread"
    with pytest.raises(ValueError, match="expected FIELD=VALUE, got 'ba_threads'"):
        settings_from_pairs(["ba_threads"])


def test_settings_from_pairs_reaches_into_groups_by_dotted_names() -> None:
    settings = settings_from_pairs(["sort.max_age=3", "sort.min_hits=2", "orb.n_features=1000"])
    assert settings == {"sort": {"max_age": 3, "min_hits": 2}, "orb": {"n_features": 1000}}
    base = config_from_dict({"sort": {"iou_threshold": 0.4}})
    cfg = config_from_dict(settings, base=base)
    assert (cfg.sort.max_age, cfg.sort.min_hits, cfg.sort.iou_threshold) == (3, 2, 0.4)
    assert cfg.n_features == 1000
    with pytest.raises(ValueError, match="sort is also given a plain value"):
        settings_from_pairs(["sort=1", "sort.max_age=3"])
    with pytest.raises(ValueError, match="sort is a group, also given fields"):
        settings_from_pairs(["sort.max_age=3", "sort=1"])
    with pytest.raises(ValueError, match="expected FIELD=VALUE, got 'sort..max_age=3'"):
        settings_from_pairs(["sort..max_age=3"])
