"""The suite's report: ``report.md`` and a self-contained ``report.html`` (figures inlined as
base64 PNG), with the figures as PNG files in ``figures/``.

* **Table I**: camera APE (m, Sim(3)-aligned RMSE, the paper's figure) per sequence for the
  ``rgbd`` baseline, ``mono`` and ``motslam``, mean and standard deviation over the seeds, with
  the paper's ORB-SLAM3 RGB-D and MOTSLAM values beside where the sequence replays one of the
  paper's drives (:mod:`motslam.suite.paper`);
* **Table II**: AP_bv and AP_3D (IoU 0.25, Easy / Moderate / Hard) of the system's boxes and of
  its raw input detections, pooled over the seeds (KITTI scores a set);
* **Table III**: CLEAR MOT (MOTA, MOTP) in 2D (IoU 0.5) and 3D (IoU 0.25) and TrackEval's
  HOTA, pooled likewise;
* the per-sequence bar charts (spread over seeds) and the trajectories, every one stamped with
  the command and git revision that made it, and the failed tasks.
"""

from __future__ import annotations

import base64
import datetime
import html
import os
import subprocess
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

import motslam
from motslam.suite import paper
from motslam.suite.figures import bar_chart, trajectory_panels
from motslam.suite.spec import Spec

if TYPE_CHECKING:
    from motslam.suite.runner import SuiteResult

#: A report block: ("h2", text), ("p", text), ("table", header, rows), ("figure", file, caption).
Block = tuple[Any, ...]
MODES_ORDER = ("rgbd", "mono", "motslam")


def git_revision() -> str:
    """The checkout's commit (``+dirty`` with uncommitted changes), or ``unknown``."""
    here = Path(__file__).resolve().parent
    try:
        rev = subprocess.run(
            ["git", "-C", str(here), "rev-parse", "--short=12", "HEAD"],
            capture_output=True, text=True, check=True, timeout=10,
        ).stdout.strip()  # fmt: skip
        dirty = subprocess.run(
            ["git", "-C", str(here), "status", "--porcelain", "--untracked-files=no"],
            capture_output=True, text=True, check=True, timeout=10,
        ).stdout.strip()  # fmt: skip
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return rev + ("+dirty" if dirty else "")


def fmt(value: Any, digits: int) -> str:
    """A number with ``digits`` decimals, ``-`` for none."""
    if value is None or not np.isfinite(float(value)):
        return "-"
    return f"{float(value):.{digits}f}"


def spread(values: Sequence[Any], digits: int) -> str:
    """Mean ± sample standard deviation over the seeds (the value alone for one seed)."""
    v = [float(x) for x in values if x is not None and np.isfinite(float(x))]
    if not v:
        return "-"
    if len(v) == 1:
        return fmt(v[0], digits)
    return f"{fmt(np.mean(v), digits)} ± {fmt(np.std(v, ddof=1), digits)}"


class ReportData:
    """The suite's results arranged by sequence, seed, mode and front-end."""

    def __init__(self, spec: Spec, result: SuiteResult) -> None:
        self.spec = spec
        self.result = result
        plan = result.plan
        score_of = {t.deps[0]: t.key for t in plan.of_kind("score")}
        #: (sequence, frontend, mode) -> [(seed, run key, score summary or None)]
        self.runs: dict[tuple[str, str, str], list[tuple[int, str, dict[str, Any] | None]]] = {}
        for t in plan.of_kind("run"):
            p = t.params
            s = result.summaries.get(score_of.get(t.key, ""))
            key = (p["sequence"], p["frontend"], p["mode"])
            self.runs.setdefault(key, []).append((p["seed"], t.key, s))
        #: (group, frontend) -> pool summary
        self.pools: dict[tuple[str, str], dict[str, Any] | None] = {
            (t.params["group"], t.params["frontend"]): result.summaries.get(t.key)
            for t in plan.of_kind("pool")
        }

    def sequences(self) -> list[str]:
        """Sequence names in spec order."""
        return [s.name for s in self.spec.sequences]

    def frontends(self, seq: str) -> list[str]:
        """The front-ends of the sequence's depth-using runs, in spec order."""
        fes = [fe for (s, fe, m) in self.runs if s == seq and fe != "none"]
        return list(dict.fromkeys(fes))

    def camera(self, seq: str, fe: str, mode: str, field: str) -> list[Any]:
        """A camera figure of every seed's run."""
        runs = self.runs.get((seq, "none" if mode == "mono" else fe, mode), [])
        return [((s or {}).get("camera") or {}).get(field) for _, _, s in runs]

    def objects(self, seq: str, fe: str, cls: str) -> dict[str, Any] | None:
        """The pooled objects figures of a sequence (or ``all``) and front-end: the pool's,
        else the single motslam run's."""
        if (seq, fe) in self.pools:
            pool = self.pools[(seq, fe)]
            return None if pool is None else pool["objects"].get(cls)
        runs = self.runs.get((seq, fe, "motslam"), [])
        if len(runs) == 1 and runs[0][2] is not None:
            return runs[0][2]["objects"].get(cls)
        return None

    def per_seed(self, seq: str, fe: str, cls: str, part: str, field: str, level: str = "") -> list:
        """An objects figure of each seed's motslam run."""
        out = []
        for _, _, s in self.runs.get((seq, fe, "motslam"), []):
            v = ((s or {}).get("objects", {}).get(cls) or {}).get(part, {}).get(field)
            out.append(v.get(level) if isinstance(v, dict) else v)
        return out

    def kind(self, seq: str) -> tuple[str, str | None]:
        """The sequence's kind and KITTI tracking sequence (replays)."""
        s = next(x for x in self.spec.sequences if x.name == seq)
        return s.kind, s.kitti_seq


def table1(data: ReportData) -> Block:
    """Table I (module docstring)."""
    header = ["sequence", "front-end", "frames", "seeds"] + [f"{m} APE (m)" for m in MODES_ORDER]
    header += ["mono poses", "paper drive", "paper ORB3 RGB-D", "paper MOTSLAM"]
    rows = []
    for seq in data.sequences():
        kind, kitti = data.kind(seq)
        drive = paper.TRACKING_TO_DRIVE.get(kitti or "") if kind == "replay" else None
        ref = paper.TABLE1_APE.get(drive or "")
        for fe in data.frontends(seq) or ["none"]:
            cells = [spread(data.camera(seq, fe, m, "ape_sim3_m"), 3) for m in MODES_ORDER]
            frames = data.camera(seq, fe, "motslam", "num_gt") or data.camera(
                seq, fe, "rgbd", "num_gt"
            )
            n = next((int(f) for f in frames if f), None)
            seeds = len(data.runs.get((seq, "none", "mono"), [])) or len(
                data.runs.get((seq, fe, "motslam"), [])
            )
            # a monocular run is scored on the poses it has (after its initialisation)
            mono = spread(data.camera(seq, fe, "mono", "num_matched"), 0)
            rows.append(
                [seq, fe, "-" if n is None else str(n), str(seeds), *cells, mono]
                + [drive or "-", fmt(ref[0], 4) if ref else "-", fmt(ref[1], 4) if ref else "-"]
            )
    return ("table", header, rows)


def _group_rows(data: ReportData) -> list[tuple[str, str, int]]:
    """(sequence or ``all``, front-end, seeds) of Tables II and III."""
    rows = []
    fes: list[str] = []
    for seq in data.sequences():
        for fe in data.frontends(seq):
            if (seq, fe, "motslam") in data.runs:
                rows.append((seq, fe, len(data.runs[(seq, fe, "motslam")])))
                fes.append(fe)
    for fe in dict.fromkeys(fes):
        if ("all", fe) in data.pools:
            n = sum(k for s, f, k in rows if f == fe)
            rows.append(("all", fe, n))
    return rows


def table2(data: ReportData, cls: str) -> Block:
    """Table II of class ``cls``."""
    levels = ("easy", "moderate", "hard")
    header = ["sequence", "front-end", "runs", "boxes"]
    header += [f"AP_bv {x[0].upper()}" for x in levels] + [f"AP_3D {x[0].upper()}" for x in levels]
    rows = []
    for seq, fe, n in _group_rows(data):
        obj = data.objects(seq, fe, cls) or {}
        for part, name in (("system", "system"), ("raw", "raw detections")):
            p = obj.get(part, {})
            cells = [fmt((p.get(m) or {}).get(lv), 2) for m in ("ap_bev", "ap_3d") for lv in levels]
            rows.append([seq, fe, str(n), name, *cells])
    ref = [fmt(v, 2) for v in (*paper.TABLE2_AP_BEV, *paper.TABLE2_AP_3D)]
    rows.append(["paper (KITTI tracking, 21 seqs)", "real networks", "21", "MOTSLAM", *ref])
    return ("table", header, rows)


def table3(data: ReportData, cls: str) -> Block:
    """Table III of class ``cls``."""
    header = ["sequence", "front-end", "runs", "MOTA 2D", "MOTP 2D", "MOTA 3D", "MOTP 3D"]
    header += ["IDSW 2D", "HOTA (%)"]
    rows = []
    for seq, fe, n in _group_rows(data):
        p = (data.objects(seq, fe, cls) or {}).get("system", {})
        hota = p.get("hota")
        rows.append(
            [seq, fe, str(n)]
            + [fmt(p.get(k), 4) for k in ("mota_2d", "motp_2d", "mota_3d", "motp_3d")]
            + [str(p["idsw_2d"]) if p.get("idsw_2d") is not None else "-"]
            + [fmt(None if hota is None else 100.0 * hota, 2)]
        )
    t = paper.TABLE3
    ref = [fmt(t[k], 4) for k in ("mota_2d", "motp_2d", "mota_3d", "motp_3d")]
    rows.append(["paper (KITTI tracking, 21 seqs)", "real networks", "21", *ref, "-", "-"])
    return ("table", header, rows)


def _trajectory_figure(data: ReportData, seq: str, fe: str, path: Path, stamp: str) -> bool:
    from motslam.data import read_kitti_poses, read_times, read_tum_trajectory
    from motslam.viz.align import align_sim3

    root = data.result.out / "cache"
    panels = []
    seeds = sorted({seed for m in MODES_ORDER for seed, _, _ in data.runs.get(
        (seq, "none" if m == "mono" else fe, m), [])})  # fmt: skip
    for seed in seeds:
        gt_xyz, est = None, {}
        for mode in MODES_ORDER:
            key = (seq, "none" if mode == "mono" else fe, mode)
            run_key = next((k for s, k, _ in data.runs.get(key, []) if s == seed), None)
            summary = data.result.summaries.get(run_key or "")
            if not summary or not summary.get("gt"):
                continue
            gt_dir = root / summary["gt"]
            gt_T = read_kitti_poses(gt_dir / "poses.txt")
            gt_t = read_times(gt_dir / "times.txt")
            times, T = read_tum_trajectory(root / summary["out"] / "trajectory.txt")
            gt_xyz = gt_T[:, :3, 3]
            try:
                a = align_sim3(times, T, gt_t, gt_T)
            except ValueError:  # too few poses to align: the mode is left out of the panel
                continue
            est[mode] = a.points(T[a.est_index, :3, 3])
        if gt_xyz is not None:
            panels.append((f"seed {seed}", gt_xyz, est))
    if not panels:
        return False
    trajectory_panels(path, f"{seq} [{fe}]: camera path from above, Sim(3)-aligned", panels, stamp)
    return True


def figures(data: ReportData, folder: Path, stamp: str) -> list[Block]:
    """The bar charts and trajectory plots, as figure blocks."""
    folder.mkdir(parents=True, exist_ok=True)
    blocks: list[Block] = []
    groups = [(s, fe) for s in data.sequences() for fe in (data.frontends(s) or ["none"])]
    labels = [f"{s} [{fe}]" for s, fe in groups]
    series = {m: [data.camera(s, fe, m, "ape_sim3_m") for s, fe in groups] for m in MODES_ORDER}
    f = bar_chart(folder / "ape.png", labels, series, "APE RMSE (m), Sim(3)",
                  "Camera APE per sequence and mode", stamp)  # fmt: skip
    blocks.append(("figure", f, "Camera APE (Sim(3)) per sequence: bar = mean over the seeds, "
                   "whisker = standard deviation, dots = seeds."))  # fmt: skip
    series = {m: [data.camera(s, fe, m, "ape_se3_pct") for s, fe in groups] for m in MODES_ORDER}
    title = "Camera APE, SE(3)-aligned (the metric map's scale error counts)"
    f = bar_chart(folder / "ape_se3.png", labels, series, "APE RMSE (% of path), SE(3)", title,
                  stamp)  # fmt: skip
    blocks.append(("figure", f, "Camera APE (SE(3), % of the path) per sequence; spread as above."))
    obj_groups = [(s, fe) for s, fe, _ in _group_rows(data) if s != "all"]
    if obj_groups:
        labels = [f"{s} [{fe}]" for s, fe in obj_groups]
        for cls in data.spec.classes:
            series = {
                f"{part} AP_3D moderate": [
                    data.per_seed(s, fe, cls, part, "ap_3d", "moderate") for s, fe in obj_groups
                ]
                for part in ("system", "raw")
            }
            title = f"{cls}: AP_3D Moderate per seed, system vs raw detections"
            f = bar_chart(folder / f"ap_{cls.lower()}.png", labels, series, "AP_3D Moderate (%)",
                          title, stamp)  # fmt: skip
            blocks.append(("figure", f, f"{cls} AP_3D (IoU 0.25, Moderate) of each seed's run "
                           "(Table II pools the seeds instead): bar = mean, whisker = sd, "
                           "dots = seeds."))  # fmt: skip
            series = {
                name: [data.per_seed(s, fe, cls, "system", key) for s, fe in obj_groups]
                for name, key in (("MOTA 2D", "mota_2d"), ("MOTA 3D", "mota_3d"), ("HOTA", "hota"))
            }
            f = bar_chart(folder / f"mot_{cls.lower()}.png", labels, series, "fraction",
                          f"{cls}: MOTA and HOTA per seed", stamp)  # fmt: skip
            blocks.append(("figure", f, f"{cls} MOTA 2D / 3D and HOTA (fractions) of each "
                           "seed's run: bar = mean, whisker = sd, dots = seeds."))  # fmt: skip
    for s, fe in groups:
        path = folder / f"trajectory_{_slug(s)}_{fe}.png"
        if _trajectory_figure(data, s, fe, path, stamp):
            blocks.append(("figure", path, f"{s} [{fe}]: ground truth and each mode's estimate."))
    return blocks


def _slug(text: str) -> str:
    return "".join(c if c.isalnum() else "_" for c in text)


def report_blocks(
    spec: Spec, result: SuiteResult, command: str, revision: str, folder: Path
) -> list[Block]:
    """Every block of the report (figures written into ``folder/figures``)."""
    data = ReportData(spec, result)
    stamp = f"{command}  |  git {revision}  |  motslam {motslam.__version__}"
    when = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    seconds: dict[str, float] = {}
    for t in result.plan.tasks:
        took = result.summaries.get(t.key, {}).get("seconds")
        seconds[t.kind] = seconds.get(t.kind, 0.0) + (took or 0.0)
    task_time = ", ".join(f"{k} {v:.0f} s" for k, v in seconds.items())
    counts = ", ".join(
        f"{result.count(s)} {s}" for s in ("done", "cached", "failed", "skipped") if result.count(s)
    )
    blocks: list[Block] = [
        ("h1", f"motslam benchmark suite: {spec.name}"),
        (
            "p",
            f"Made by `{command}` at git `{revision}`, motslam {motslam.__version__}, {when}; "
            f"{len(result.plan.tasks)} tasks ({counts}) in {result.wall_s:.0f} s "
            f"({result.where}); the tasks took {sum(seconds.values()):.0f} s of worker time "
            f"when they ran ({task_time}).",
        ),  # fmt: skip
        (
            "p",
            "Synthetic scenarios and replays are rendered (docs/design.md section 6); "
            "`oracle` inputs are the ground truth degraded to the networks' error levels, "
            "`precomputed` the replayed sequence's real RRC 2D and PointRCNN 3D detections "
            "with the oracle's depth. `mono` runs on the images alone.",
        ),  # fmt: skip
        ("h2", "Table I: camera APE per sequence"),
        (
            "p",
            "APE: translation RMSE (m) after a Sim(3) alignment (evo), mean ± sample standard "
            "deviation over the seeds. The paper's columns are its KITTI raw drive of the "
            "same recording (matched by frame count and calibration date, docs/design.md "
            "section 9), run whole with the real networks; a replay renders the recording's "
            "motion and may be shorter. `mono poses`: the poses a monocular run has (it "
            "starts after its two-view initialisation), on which its APE is scored.",
        ),  # fmt: skip
        table1(data),
    ]
    for cls in spec.classes:
        blocks += [
            ("h2", f"Table II: 3D detection AP, {cls}"),
            (
                "p",
                "KITTI AP|R40 (%) at IoU 0.25, Easy / Moderate / Hard (the devkit's rules and "
                "sampling), of the system's boxes (`tracks.txt`) and of its raw input "
                "detections scoring >= 0.9, the rows of all seeds (and, in `all`, of all "
                "sequences) pooled as KITTI scores a set. The devkit's sampling "
                "under-reports below 40 ground-truth boxes.",
            ),  # fmt: skip
            table2(data, cls),
            ("h2", f"Table III: tracking, {cls}"),
            (
                "p",
                "CLEAR MOT (motmetrics, KITTI rules) in 2D (IoU 0.5) and 3D (IoU 0.25), MOTP "
                "the mean IoU of matches, and TrackEval's HOTA (the metric KITTI's tracking "
                "benchmark ranks by, 2D boxes), pooled over the seeds and sequences as in "
                "Table II.",
            ),  # fmt: skip
            table3(data, cls),
        ]
    blocks.append(("h2", "Figures"))
    blocks += figures(data, folder / "figures", stamp)
    bad = [(k, v) for k, v in result.failures.items()]
    if bad:
        by_key = result.plan.by_key()
        rows = [[by_key[k].label, result.status[k], v] for k, v in bad]
        blocks += [("h2", "Failed and skipped tasks"), ("table", ["task", "status", "error"], rows)]
    return blocks


def to_markdown(blocks: list[Block], base: Path) -> str:
    """The blocks as markdown (figures linked relative to ``base``)."""
    out = []
    for b in blocks:
        if b[0] == "h1":
            out.append(f"# {b[1]}")
        elif b[0] == "h2":
            out.append(f"## {b[1]}")
        elif b[0] == "p":
            out.append(b[1])
        elif b[0] == "table":
            header, rows = b[1], b[2]
            lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
            lines += ["| " + " | ".join(r) + " |" for r in rows]
            out.append("\n".join(lines))
        elif b[0] == "figure":
            rel = Path(b[1]).relative_to(base)
            out.append(f"![{b[2]}]({rel.as_posix()})\n\n*{b[2]}*")
    return "\n\n".join(out) + "\n"


def _inline(text: str) -> str:
    """Markdown code spans as HTML, the rest escaped."""
    parts = html.escape(text).split("`")
    return "".join(f"<code>{p}</code>" if i % 2 else p for i, p in enumerate(parts))


def to_html(blocks: list[Block], title: str) -> str:
    """The blocks as one self-contained HTML page (figures inlined as base64 PNG)."""
    body = []
    for b in blocks:
        if b[0] in ("h1", "h2"):
            body.append(f"<{b[0]}>{_inline(b[1])}</{b[0]}>")
        elif b[0] == "p":
            body.append(f"<p>{_inline(b[1])}</p>")
        elif b[0] == "table":
            head = "".join(f"<th>{html.escape(h)}</th>" for h in b[1])
            rows = "".join(
                "<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in r) + "</tr>" for r in b[2]
            )
            body.append(f"<table><thead><tr>{head}</tr></thead><tbody>{rows}</tbody></table>")
        elif b[0] == "figure":
            data = base64.b64encode(Path(b[1]).read_bytes()).decode()
            body.append(
                f'<figure><img src="data:image/png;base64,{data}" alt="{html.escape(b[2])}">'
                f"<figcaption>{_inline(b[2])}</figcaption></figure>"
            )
    style = (
        "body{font-family:sans-serif;max-width:1200px;margin:2em auto;padding:0 1em}"
        "table{border-collapse:collapse;font-size:13px;margin:1em 0}"
        "td,th{border:1px solid #ccc;padding:3px 7px;text-align:right}"
        "td:first-child,th:first-child{text-align:left}img{max-width:100%}"
        "figcaption{font-size:13px;color:#444}code{background:#f3f3f3}"
    )
    return (
        f"<!DOCTYPE html>\n<html><head><meta charset='utf-8'><title>{html.escape(title)}"
        f"</title><style>{style}</style></head><body>\n" + "\n".join(body) + "\n</body></html>\n"
    )


def write_report(
    spec: Spec,
    result: SuiteResult,
    command: str | None = None,
    folder: str | os.PathLike[str] | None = None,
) -> Path:
    """Write ``report.md``, ``report.html`` and ``figures/`` into ``folder`` (default: the
    suite's folder); the markdown file."""
    cmd = command or "motslam.suite.run_suite(...)"
    where = Path(folder) if folder is not None else result.out
    where.mkdir(parents=True, exist_ok=True)
    blocks = report_blocks(spec, result, cmd, git_revision(), where)
    md = where / "report.md"
    md.write_text(to_markdown(blocks, where))
    (where / "report.html").write_text(to_html(blocks, f"motslam suite {spec.name}"))
    return md
