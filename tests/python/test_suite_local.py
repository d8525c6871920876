"""``motslam suite`` on a local Ray (2 CPUs, loopback only): the same metrics as the runs made
one by one without it, a cache that saves every task, a resume after an interruption, the
report's tables against ``motslam.eval`` run directly, and the networks as Ray actors."""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytest.importorskip("ray", reason="the suite runs on Ray (pip install .[suite])")
try:  # torchvision's ops library segfaults when first loaded after an EGL context exists
    import torchvision  # noqa: F401  (motslam.sim renders through EGL below)
except ImportError:
    pass

from ray_fixtures import (  # noqa: E402
    FRAMES,
    PARTS,
    TINY,
    H,
    W,
    local_ray,
    loopback_env,
    shared_out,
    shutdown_and_check,
)

from motslam.config_file import config_from_dict  # noqa: E402
from motslam.data import read_tracking_labels, read_tum_trajectory  # noqa: E402
from motslam.eval import (  # noqa: E402
    clear_mot_sequences,
    evaluate_results,
    hota_kitti,
    kitti_ap,
    write_metrics_json,
)
from motslam.run import run_sequence  # noqa: E402
from motslam.suite import build_plan, parse_spec, run_suite  # noqa: E402
from motslam.suite.cache import Cache  # noqa: E402
from motslam.suite.report import fmt, spread  # noqa: E402
from motslam.suite.runner import SuiteResult  # noqa: E402


@pytest.fixture(scope="module")
def ray_local() -> Iterator[None]:
    with loopback_env():
        started = local_ray(2)
        try:
            yield
        finally:
            shutdown_and_check(started)


@pytest.fixture(scope="module")
def tiny(ray_local: None, tmp_path_factory: pytest.TempPathFactory) -> SuiteResult:
    out = shared_out(tmp_path_factory)
    return run_suite(parse_spec(TINY), out, workers=2, progress=False, command="pytest tiny")


def _json(metrics: dict[str, Any], tmp: Path) -> dict[str, Any]:
    """``metrics`` as metrics.json holds them (NaN as null)."""
    return dict(json.loads(write_metrics_json(tmp, metrics).read_text()))


def test_two_workers_give_the_serial_runs_metrics(tiny: SuiteResult, tmp_path: Path) -> None:
    plan = tiny.plan
    assert tiny.count("done") == len(plan.tasks) and not tiny.failures
    cache = Cache(tiny.out / "cache")
    assert sorted(cache.executions()) == sorted(t.key for t in plan.tasks)
    assert len({s["pid"] for s in tiny.summaries.values()}) >= 2  # two workers took tasks
    score_of = {t.deps[0]: t for t in plan.of_kind("score")}
    for run in plan.of_kind("run"):
        p = run.params
        # the same run made directly, on the same rendered sequence (rendering is
        # byte-reproducible, tests/python/test_sim_generate.py)
        seq = cache.root / tiny.summaries[run.deps[0]]["seq"]
        out = tmp_path / f"{run.key}"
        config = config_from_dict(TINY["config"])
        run_sequence(seq, out, frontend="oracle", mode=p["mode"], seed=p["seed"],
                     progress=False, evaluate=False, config=config)  # fmt: skip
        direct = _json(evaluate_results(out, seq, classes=["Car"], write=False), tmp_path / "m")
        score = cache.path(score_of[run.key].key) / "metrics.json"
        suite = json.loads(score.read_text())
        assert direct["trajectory"] is not None
        for part in PARTS:
            assert suite[part] == direct[part], (run.label, part)


def test_a_second_call_takes_everything_from_the_cache(tiny: SuiteResult) -> None:
    cache = Cache(tiny.out / "cache")
    before = cache.executions()
    report = (tiny.out / "report.md").read_text()
    again = run_suite(parse_spec(TINY), tiny.out, workers=2, progress=False, command="pytest tiny")
    assert again.count("cached") == len(again.plan.tasks)
    assert cache.executions() == before  # not one task executed
    strip = lambda text: [ln for ln in text.splitlines() if not ln.startswith("Made by")]  # noqa: E731
    assert strip((tiny.out / "report.md").read_text()) == strip(report)


def test_an_interrupted_suite_resumes(tiny: SuiteResult) -> None:
    # another setting on one of the sequences: the render is the tiny suite's, the runs new
    spec = parse_spec(
        {**TINY, "config": {"sort": {"max_age": 5}}, "sequences": [TINY["sequences"][0]]}
    )
    out = tiny.out
    cache = Cache(out / "cache")
    keys = [t.key for t in build_plan(spec).tasks]
    before = cache.executions()
    assert cache.done(keys[0]) and not any(cache.done(k) for k in keys[1:])

    def interrupt(task: Any, status: str) -> None:
        if task.kind == "run":  # the first run done: stop (a run in flight is cancelled)
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_suite(spec, out, workers=2, progress=False, report=False, on_task_done=interrupt)
    first = cache.executions()
    finished = {k for k in keys if cache.done(k)}
    assert keys[0] not in first[len(before) :]  # the render came from the cache
    assert 1 < len(finished) < len(keys)
    again = run_suite(spec, out, workers=2, progress=False, report=False)
    assert again.count("done") + again.count("cached") == len(keys)
    # the second call executed exactly what the first left unfinished, each once
    assert sorted(cache.executions()[len(first) :]) == sorted(set(keys) - finished)
    assert not list((out / "cache").glob("*/*.partial-*"))
    assert all(cache.done(k) for k in keys)


def _table(md: str, title: str) -> list[list[str]]:
    """The body rows of the first markdown table after the heading that starts with ``title``."""
    lines = md.split(f"## {title}", 1)[1].splitlines()
    start = next(i for i, ln in enumerate(lines) if ln.startswith("|"))
    rows = []
    for ln in lines[start + 2 :]:
        if not ln.startswith("|"):
            break
        rows.append([c.strip() for c in ln.strip("|").split("|")])
    return rows


def test_the_report_tables_hold_the_eval_figures(tiny: SuiteResult) -> None:
    md = (tiny.out / "report.md").read_text()
    root = tiny.out / "cache"
    runs: dict[tuple[str, str], list[tuple[Path, Path]]] = {}
    for t in tiny.plan.of_kind("run"):
        s = tiny.summaries[t.key]
        runs.setdefault((t.params["sequence"], t.params["mode"]), []).append(
            (root / s["out"], root / s["gt"])
        )
    # Table I: the APE of motslam.eval (one seed each here: the value itself)
    table1 = {r[0]: r for r in _table(md, "Table I")}
    for seq in ("urban", "parked"):
        for col, mode in ((4, "rgbd"), (6, "motslam")):
            apes = [
                evaluate_results(o, g, write=False)["trajectory"]["sim3"]["ape_m"]["rmse"]
                for o, g in runs[(seq, mode)]
            ]
            assert table1[seq][col] == spread(apes, 3)
    assert table1["urban"][5] == "-"  # no mono in this spec
    assert (
        spread([1.0, 2.0, 4.0], 3) == f"{np.mean([1, 2, 4]):.3f} ± {np.std([1, 2, 4], ddof=1):.3f}"
    )
    # Tables II and III: the rows of every seed and sequence pooled, as KITTI scores a set
    groups = (("urban", ["urban"]), ("parked", ["parked"]), ("all", ["urban", "parked"]))
    for group, seqs in groups:
        pairs = [(o, g) for s in seqs for o, g in runs[(s, "motslam")]]
        gts = [read_tracking_labels(g / "label_02.txt") for _, g in pairs]
        hyps = [read_tracking_labels(o / "tracks.txt") for o, _ in pairs]
        raws = [read_tracking_labels(o / "detections.txt") for o, _ in pairs]
        h3 = [h.select(h.has_box3d) for h in hyps]
        r3 = [r.select(r.has_box3d) for r in raws]
        rows = [r for r in _table(md, "Table II") if r[0] == group]
        for row, dets in zip(rows, (h3, r3), strict=True):
            want = [kitti_ap(gts, dets, "Car", metric=m)[lv] for m in ("bev", "3d")
                    for lv in ("easy", "moderate", "hard")]  # fmt: skip
            assert row[4:] == [fmt(v, 2) for v in want]
        names = [f"s{i}" for i in range(len(pairs))]
        row = next(r for r in _table(md, "Table III") if r[0] == group)
        seqs2 = dict(zip(names, zip(gts, hyps, strict=True), strict=True))
        seqs3 = dict(zip(names, zip(gts, h3, strict=True), strict=True))
        m2 = clear_mot_sequences(seqs2, "2d", 0.5, "Car")["overall"]
        m3 = clear_mot_sequences(seqs3, "3d", 0.25, "Car")["overall"]
        hota = hota_kitti(seqs2, "Car")["overall"]["hota"]
        assert row[3:7] == [fmt(m2["mota"], 4), fmt(m2["motp_iou"], 4), fmt(m3["mota"], 4),
                            fmt(m3["motp_iou"], 4)]  # fmt: skip
        assert row[8] == fmt(100 * hota, 2)
        assert np.isfinite(m2["mota"]) and np.isfinite(hota)
    # the paper's rows, and the page that holds every figure inline
    assert "| paper (KITTI tracking, 21 seqs) | real networks | 21 | 0.5996 | 0.8362" in md
    page = (tiny.out / "report.html").read_text()
    pngs = sorted((tiny.out / "figures").glob("*.png"))
    assert len(pngs) >= 5 and page.count("data:image/png;base64,") == len(pngs)
    assert all(f"figures/{p.name}" in md for p in pngs)
    assert "git " in md and "pytest tiny" in md


def test_the_neural_frontend_runs_on_network_actors(tiny: SuiteResult, tmp_path: Path) -> None:
    torch = pytest.importorskip("torch")
    from motslam.frontends import NeuralFrontend
    from motslam.loaders import SequenceLoader
    from motslam.run import run_loader
    from motslam.suite.actors import build_network

    nets = {"networks": ["bts"], "random_init": True, "seed": 3}
    spec = parse_spec(
        {
            "name": "neural",
            "width": W,
            "height": H,
            "modes": ["rgbd"],
            "frontends": ["neural"],
            "networks": nets,
            "sequences": [TINY["sequences"][0]],  # the tiny suite's render
        }
    )
    res = run_suite(spec, tiny.out, workers=2, progress=False, report=False)
    assert res.count("cached") == 1 and res.count("done") == 2, res.failures  # render cached
    run = res.plan.of_kind("run")[0]
    summary = res.summaries[run.key]
    times, poses = read_tum_trajectory(res.out / "cache" / summary["out"] / "trajectory.txt")
    assert len(times) == FRAMES
    # the same random network in this process gives the same depth, hence the same poses
    torch.set_num_threads(1)
    seq = res.out / "cache" / res.summaries[run.deps[0]]["seq"]
    local = build_network("bts", spec.networks, "cpu")  # type: ignore[arg-type]
    run_loader(NeuralFrontend(SequenceLoader(seq), bts=local), tmp_path / "direct", mode="rgbd",
               progress=False, evaluate=False)  # fmt: skip
    times_d, poses_d = read_tum_trajectory(tmp_path / "direct" / "trajectory.txt")
    assert np.array_equal(times_d, times) and np.array_equal(poses_d, poses)
