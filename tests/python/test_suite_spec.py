"""The suite's spec, task graph, cache keys and cache folders (no Ray needed)."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import pytest
import yaml

import motslam
from motslam.suite.cache import Cache
from motslam.suite.plan import build_plan
from motslam.suite.spec import DEFAULT_SPEC, load_spec, parse_spec

TINY: dict[str, Any] = {
    "name": "tiny",
    "width": 416,
    "height": 128,
    "modes": ["rgbd", "mono", "motslam"],
    "sequences": [
        {"scenario": "urban", "frames": 10, "seeds": [0, 1]},
        {"scenario": "parked", "frames": 10},
    ],
}


def test_default_spec_is_the_matrix_it_says() -> None:
    spec = load_spec()
    data = yaml.safe_load(DEFAULT_SPEC)
    plan = build_plan(spec)
    seeds = sum(len(s.get("seeds", [0])) for s in data["sequences"])
    assert len(plan.of_kind("render")) == seeds
    # one front-end per sequence: one run and one score per mode
    assert len(plan.of_kind("run")) == len(plan.of_kind("score")) == seeds * len(data["modes"])
    # each scenario's seeds pooled, and the oracle's scenarios together
    assert {t.params["group"] for t in plan.of_kind("pool")} == {
        "urban",
        "parked",
        "highway",
        "all",
    }
    replay = next(s for s in spec.sequences if s.kind == "replay")
    assert spec.kitti_root is not None and Path(spec.kitti_root, "label_02").is_dir()
    assert replay.frontends == ("precomputed",)


def test_every_task_follows_the_tasks_it_reads() -> None:
    plan = build_plan(parse_spec(TINY))
    seen: set[str] = set()
    for t in plan.tasks:
        assert set(t.deps) <= seen, t.label
        seen.add(t.key)
    mono = [t for t in plan.of_kind("run") if t.params["mode"] == "mono"]
    assert {t.params["frontend"] for t in mono} == {"none"} and len(mono) == 3


def test_keys_change_with_what_makes_the_output(monkeypatch: pytest.MonkeyPatch) -> None:
    base = build_plan(parse_spec(TINY))
    again = build_plan(parse_spec(TINY))
    assert [t.key for t in base.tasks] == [t.key for t in again.tasks]
    changed = build_plan(parse_spec({**TINY, "config": {"min_detection_score": 0.8}}))
    for kind in ("render", "run", "score", "pool"):
        before = {t.key for t in base.of_kind(kind)}
        after = {t.key for t in changed.of_kind(kind)}
        # a setting re-runs the runs and what reads them, never the renders
        assert (before == after) == (kind == "render"), kind
    monkeypatch.setattr(motslam, "__version__", motslam.__version__ + ".post1")
    bumped = build_plan(parse_spec(TINY))
    assert not {t.key for t in bumped.tasks} & {t.key for t in base.tasks}


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"sequence": []}, "sequence: unknown key"),
        ({"sequences": []}, "sequences: expected a non-empty list"),
        ({"modes": ["stereo"]}, "modes: expected names among"),
        ({"config": {"no_such_field": 1}}, "no_such_field"),
        ({"sequences": [{"scenario": "moon"}]}, "sequences[0].scenario"),
        ({"sequences": [{"scenario": "urban", "seeds": [-1]}]}, "sequences[0].seeds"),
        ({"sequences": [{"scenario": "urban", "frames": 2}]}, "sequences[0].frames"),
        ({"sequences": [{"scenario": "urban", "replay": "0003"}]}, "exactly one of"),
        ({"sequences": [{"scenario": "urban"}, {"scenario": "urban"}]}, "two sequences"),
        ({"frontends": ["neural"]}, "networks: a sequence uses the neural front-end"),
        ({"networks": {"networks": ["bts"]}}, "networks.weights"),
        ({"max_retries": -1}, "max_retries"),
    ],
)
def test_bad_specs_name_the_field(change: dict[str, Any], message: str) -> None:
    with pytest.raises(ValueError, match=re.escape(message)):
        parse_spec({**TINY, **change})


def test_a_replay_needs_its_kitti_files(tmp_path: Path) -> None:
    spec = parse_spec({**TINY, "kitti_root": str(tmp_path), "sequences": [{"replay": 3}]})
    assert spec.sequences[0].kitti_seq == "0003"
    with pytest.raises(ValueError, match="kitti_root: no .*0003.txt"):
        build_plan(spec)


def test_staging_is_all_or_nothing(tmp_path: Path) -> None:
    cache = Cache(tmp_path / "cache")
    cache.create()
    key = "run-0123"
    with pytest.raises(RuntimeError, match="boom"), cache.staging(key) as folder:
        (folder / "half.txt").write_text("x")
        raise RuntimeError("boom")
    assert not cache.path(key).exists() and not list(cache.path(key).parent.iterdir())
    with cache.staging(key) as folder:
        (folder / "out.txt").write_text("y")
        Cache.finish(folder, {"answer": 42})
    assert cache.done(key) and cache.summary(key) == {"answer": 42}
    assert (cache.path(key) / "out.txt").read_text() == "y"
    # a folder some killed task left is removed before the next suite starts
    (cache.path(key).parent / f"{key}.partial-99999").mkdir()
    assert cache.clean_partial() == 1


def test_a_worker_that_does_not_see_the_cache_says_so(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="on a cluster --out must be on a filesystem"):
        Cache(tmp_path / "elsewhere").check_visible()


def test_the_command_prints_its_spec_and_names_what_is_missing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from motslam.cli import main

    assert main(["suite", "--print-spec"]) == 0
    assert yaml.safe_load(capsys.readouterr().out) == yaml.safe_load(DEFAULT_SPEC)
    assert main(["suite"]) == 2
    assert "out: motslam suite needs --out DIR" in capsys.readouterr().err
    bad = tmp_path / "bad.yaml"
    bad.write_text("sequences: [{scenario: urban, seeds: [x]}]\n")
    assert main(["suite", str(bad), "--out", str(tmp_path / "o"), "--serial"]) == 2
    assert "sequences[0].seeds" in capsys.readouterr().err
