"""Settings files: :class:`motslam.Config` to and from plain dicts, YAML and JSON.

``motslam.Config`` is the C++ settings struct bound by pybind11 from its field table
(``config.h``; :func:`motslam._core.config_fields`). Its fields are found by introspection
(every ``property`` of the class) and the groups from the table, so a field added to the table
is saved and loaded without a change here. The dict form nests the groups and keeps the rest
flat::

    camera: {fx: 721.5377, fy: 721.5377, cx: 609.5593, cy: 172.854, width: 1242, height: 375}
    orb: {n_features: 2000, scale_factor: 1.2, n_levels: 8, ini_fast: 20, min_fast: 7}
    mode: motslam
    fps: 10.0
    ...

Loading is strict: an unknown key raises ``ValueError`` naming it, a value of the wrong type
raises ``ValueError`` naming the field and the type expected; keys that are absent keep their
defaults. Numbers round-trip exactly (floats are written with ``repr``).
"""

from __future__ import annotations

import json
import os
import re
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import yaml

from motslam import _core

#: ``Config`` fields saved under ``orb:`` (the ORB extractor's settings, flat attributes of a
#: Python ``Config``).
ORB_FIELDS = tuple(f["attribute"] for f in _core.config_fields() if f["group"] == "orb")
#: ``PinholeCamera`` fields saved under ``camera:``, in constructor order.
CAMERA_FIELDS = ("fx", "fy", "cx", "cy", "width", "height")
_CAMERA_TYPES: dict[str, type] = {
    "fx": float,
    "fy": float,
    "cx": float,
    "cy": float,
    "width": int,
    "height": int,
}
_SCALARS = (bool, int, float, str)


def config_fields() -> dict[str, type]:
    """Every field of :class:`motslam.Config` with the Python type of its value.

    Found by introspection of the bound class (its properties), in declaration order.
    """
    default = _core.Config()
    out: dict[str, type] = {}
    for name, attr in vars(_core.Config).items():
        if isinstance(attr, property) and not name.startswith("_"):
            out[name] = type(getattr(default, name))
    return out


def field_docs() -> dict[str, str]:
    """The one-line description of each documented ``Config`` field (from the binding)."""
    docs: dict[str, str] = {}
    for name, attr in vars(_core.Config).items():
        if isinstance(attr, property) and attr.__doc__:
            text = " ".join(attr.__doc__.split())
            if text and not text.startswith("(self"):
                docs[name] = text
    return docs


def _camera_to_dict(camera: _core.PinholeCamera) -> dict[str, Any]:
    return {name: getattr(camera, name) for name in CAMERA_FIELDS}


def _struct_fields(kind: type) -> dict[str, type] | None:
    """The scalar fields of a nested settings struct bound with properties (``SortConfig``),
    or None when ``kind`` is not one (no default constructor, or a non-scalar field)."""
    try:
        default = kind()
    except TypeError:
        return None
    out: dict[str, type] = {}
    for name, attr in vars(kind).items():
        if isinstance(attr, property) and not name.startswith("_"):
            value_type = type(getattr(default, name))
            if value_type not in _SCALARS or attr.fset is None:
                return None
            out[name] = value_type
    return out or None


def _struct_to_dict(value: Any, fields: dict[str, type]) -> dict[str, Any]:
    return {name: getattr(value, name) for name in fields}


def _struct_from_dict(where: str, kind: type, fields: dict[str, type], d: Any, base: Any) -> Any:
    """A copy of ``base`` with the keys of ``d`` set (strictly: unknown keys and wrong types
    raise ``ValueError`` naming them)."""
    if not isinstance(d, Mapping):
        raise ValueError(
            f"{where}: expected a mapping with keys among {', '.join(fields)}, "
            f"got {type(d).__name__}"
        )
    unknown = sorted(set(map(str, d)) - set(fields))
    if unknown:
        raise ValueError(f"{where}: unknown keys {', '.join(unknown)}")
    out = kind()
    for name in fields:
        setattr(out, name, getattr(base, name))
    for name, value in d.items():
        try:
            setattr(out, name, _check_type(f"{where}.{name}", value, fields[name]))
        except TypeError as err:
            raise ValueError(f"{where}.{name}: {err}") from None
    return out


def config_to_dict(cfg: _core.Config) -> dict[str, Any]:
    """A plain dict of every setting of ``cfg`` (``camera`` and ``orb`` nested).

    Raises ``TypeError`` for a field whose value type this module cannot write (a new kind
    of bound field; the round-trip test reports it).
    """
    fields = config_fields()
    out: dict[str, Any] = {}
    orb: dict[str, Any] = {}
    for name, kind in fields.items():
        value = getattr(cfg, name)
        if kind is _core.PinholeCamera:
            out[name] = _camera_to_dict(value)
        elif kind in _SCALARS:
            (orb if name in ORB_FIELDS else out)[name] = value
        elif (struct := _struct_fields(kind)) is not None:
            out[name] = _struct_to_dict(value, struct)
        else:
            raise TypeError(f"Config.{name}: cannot write a value of type {kind.__name__}")
    if orb:
        out["orb"] = orb
    return out


_YAML_1_1_EXPONENT = re.compile(r"[-+]?(\d+\.?\d*|\.\d+)[eE][-+]?\d+")


def _check_type(where: str, value: Any, kind: type) -> Any:
    """``value`` as ``kind``, or ``ValueError`` naming ``where`` and the expected type."""
    # PyYAML follows YAML 1.1, where 1e-6 (no dot) is a string; it is a number to anyone else.
    if kind is float and isinstance(value, str) and _YAML_1_1_EXPONENT.fullmatch(value.strip()):
        value = float(value)
    ok: bool
    if kind is bool:
        ok = isinstance(value, bool)
    elif kind is int:
        ok = isinstance(value, int) and not isinstance(value, bool)
    elif kind is float:
        ok = isinstance(value, (int, float)) and not isinstance(value, bool)
    else:
        ok = isinstance(value, kind)
    if not ok:
        raise ValueError(f"{where}: expected {kind.__name__}, got {type(value).__name__} {value!r}")
    return float(value) if kind is float else value


def _camera_from_dict(where: str, d: Any) -> _core.PinholeCamera:
    if not isinstance(d, Mapping):
        raise ValueError(
            f"{where}: expected a mapping with keys {', '.join(CAMERA_FIELDS)}, "
            f"got {type(d).__name__}"
        )
    unknown = sorted(set(d) - set(CAMERA_FIELDS))
    if unknown:
        raise ValueError(f"{where}: unknown keys {', '.join(map(str, unknown))}")
    missing = [k for k in CAMERA_FIELDS if k not in d]
    if missing:
        raise ValueError(f"{where}: missing keys {', '.join(missing)}")
    values = [_check_type(f"{where}.{k}", d[k], _CAMERA_TYPES[k]) for k in CAMERA_FIELDS]
    return _core.PinholeCamera(*values)


def _set(cfg: _core.Config, name: str, value: Any) -> None:
    try:
        setattr(cfg, name, value)
    except (TypeError, ValueError) as err:
        raise ValueError(f"Config.{name}: {err}") from None


def settings_from_pairs(pairs: Iterable[str]) -> dict[str, Any]:
    """``["FIELD=VALUE", ...]`` (a command line's ``--set``) as a dict for
    :func:`config_from_dict`, each VALUE read as YAML (``10``, ``0.3``, ``true``, ``thread``).
    A dotted FIELD reaches into a group: ``sort.max_age=3`` gives ``{"sort": {"max_age": 3}}``.

    Raises:
        ValueError: an item without ``=`` or with an empty name part, or a group also given a
            plain value, named.
    """
    out: dict[str, Any] = {}
    for item in pairs:
        key, sep, value = item.partition("=")
        *groups, leaf = key.split(".")
        if not sep or not all([*groups, leaf]):
            raise ValueError(f"--set: expected FIELD=VALUE, got {item!r}")
        target = out
        for depth, group in enumerate(groups):
            target = target.setdefault(group, {})
            if not isinstance(target, dict):
                name = ".".join(groups[: depth + 1])
                raise ValueError(f"--set {item}: {name} is also given a plain value")
        if isinstance(target.get(leaf), dict):
            raise ValueError(f"--set {item}: {key} is a group, also given fields")
        target[leaf] = yaml.safe_load(value)
    return out


def config_from_dict(d: Mapping[str, Any], base: _core.Config | None = None) -> _core.Config:
    """A :class:`motslam.Config` from a dict of :func:`config_to_dict`'s form.

    Keys absent from ``d`` keep the value of ``base`` (default: ``Config()``'s defaults).
    The ORB settings may also be given flat (``n_features: 1000`` at the top level).

    Raises:
        ValueError: unknown keys (all of them named), a value of the wrong type (the field and
            the expected type named), or a value the field refuses (e.g. an unknown ``mode``).
    """
    if not isinstance(d, Mapping):
        raise ValueError(f"config: expected a mapping of settings, got {type(d).__name__}")
    cfg = _core.Config()
    if base is not None:
        _apply(cfg, config_to_dict(base))
    _apply(cfg, d)
    return cfg


def _apply(cfg: _core.Config, d: Mapping[str, Any]) -> None:
    fields = config_fields()
    flat: dict[str, Any] = {}
    unknown: list[str] = []
    for key, value in d.items():
        if key == "orb":
            if not isinstance(value, Mapping):
                raise ValueError(f"orb: expected a mapping, got {type(value).__name__}")
            for sub, sub_value in value.items():
                if sub in ORB_FIELDS and sub in fields:
                    flat[sub] = sub_value
                else:
                    unknown.append(f"orb.{sub}")
        elif key in fields:
            flat[key] = value
        else:
            unknown.append(str(key))
    if unknown:
        raise ValueError(
            f"config: unknown keys {', '.join(unknown)} "
            f"(known: {', '.join(sorted([*fields, 'orb']))})"
        )
    for name, value in flat.items():
        kind = fields[name]
        where = f"orb.{name}" if name in ORB_FIELDS else name
        if kind is _core.PinholeCamera:
            _set(cfg, name, _camera_from_dict(where, value))
        elif kind not in _SCALARS and (struct := _struct_fields(kind)) is not None:
            _set(cfg, name, _struct_from_dict(where, kind, struct, value, getattr(cfg, name)))
        else:
            _set(cfg, name, _check_type(where, value, kind))


def copy_config(cfg: _core.Config) -> _core.Config:
    """An independent copy of ``cfg``."""
    return config_from_dict(config_to_dict(cfg))


def _format(path: Path) -> str:
    suffix = path.suffix.lower()
    if suffix in (".yaml", ".yml"):
        return "yaml"
    if suffix == ".json":
        return "json"
    raise ValueError(f"path: expected a .yaml, .yml or .json file name, got {os.fspath(path)}")


def _yaml_with_comments(d: dict[str, Any]) -> str:
    text = yaml.safe_dump(d, sort_keys=False, default_flow_style=False)
    docs = field_docs()
    lines = ["# motslam.Config (motslam run --config FILE); absent keys keep their defaults."]
    for line in text.splitlines():
        key = line.strip().split(":", 1)[0]
        doc = docs.get(key)
        if doc and ":" in line and not line.rstrip().endswith(":"):
            line = f"{line}  # {doc}"
        lines.append(line)
    return "\n".join(lines) + "\n"


def save_config(path: str | os.PathLike[str], cfg: _core.Config) -> Path:
    """Write ``cfg`` to ``path`` (``.yaml``/``.yml`` with one comment per documented field, or
    ``.json``); returns the path."""
    out = Path(path)
    d = config_to_dict(cfg)
    if _format(out) == "json":
        out.write_text(json.dumps(d, indent=2) + "\n")
    else:
        out.write_text(_yaml_with_comments(d))
    return out


def load_config(path: str | os.PathLike[str], base: _core.Config | None = None) -> _core.Config:
    """Read a settings file of :func:`save_config` (or a hand-written subset of one).

    Raises ``ValueError`` naming the file: for a syntax error (with its line), unknown keys
    or wrong types.
    """
    src = Path(path)
    fmt = _format(src)
    text = src.read_text()
    try:
        if fmt == "json":
            data = json.loads(text) if text.strip() else {}
        else:
            data = yaml.safe_load(text)
    except json.JSONDecodeError as err:
        raise ValueError(f"{os.fspath(src)}:{err.lineno}: {err.msg}") from None
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        line = f":{mark.line + 1}" if mark is not None else ""
        raise ValueError(f"{os.fspath(src)}{line}: not valid YAML ({err})") from None
    if data is None:
        data = {}
    try:
        return config_from_dict(data, base=base)
    except ValueError as err:
        raise ValueError(f"{os.fspath(src)}: {err}") from None
