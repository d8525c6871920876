"""Where the engine's time goes, from a ``perf record --call-graph dwarf`` of a benchmark.

Usage:
    perf record -F 250 --call-graph dwarf,16384 -o perf.data -- \\
        .venv/bin/python benchmarks/bench_realtime.py --urban-frames 0 --kitti-root DIR
    perf script -i perf.data -F tid,period,ip,sym,dso > perf.txt
    .venv/bin/python benchmarks/perf_breakdown.py perf.txt [--exclude LocalMapper::process]
        [--top 25]

Keeps the samples whose call chain holds a ``motslam::`` frame (the engine: the step on the
calling thread, and the extraction of pyramid levels on OpenCV's worker threads) and none
matching ``--exclude`` (by default local mapping, which runs on keyframes only and is moving to
its own thread), so the figures are the per-frame cost of the step. Prints the share of those
samples per stage of ``System::step`` (the first frame below it in the chain; worker-thread
samples are put under the engine function that handed them out), per shared object of the
leaf frame, per leaf function, and per engine function with all it calls.
"""

from __future__ import annotations

import argparse
import re
from collections import Counter
from collections.abc import Iterator
from pathlib import Path

FRAME = re.compile(r"^\s*[0-9a-f]+\s+(?P<sym>.*?)\s+\((?P<dso>[^()]*)\)\s*$")


def samples(path: Path) -> Iterator[tuple[int, list[tuple[str, str]]]]:
    """Each sample of a ``perf script`` text: its period and its frames, leaf first."""
    period = 0
    frames: list[tuple[str, str]] = []
    header = True
    with path.open(errors="replace") as f:
        for line in f:
            if not line.strip():
                if frames:
                    yield period, frames
                frames, header = [], True
                continue
            if header:
                fields = line.split()
                period = int(fields[1]) if len(fields) > 1 and fields[1].isdigit() else 1
                header = False
                continue
            m = FRAME.match(line)
            if m:
                sym = re.sub(r"\+0x[0-9a-f]+$", "", m["sym"])
                frames.append((sym, Path(m["dso"]).name))
    if frames:
        yield period, frames


def stage_of(frames: list[tuple[str, str]]) -> str:
    """The engine function the sample's time belongs to: the child of System::step, else the
    outermost motslam:: frame (a worker thread's entry into the engine)."""
    names = [s for s, _ in frames]
    for i, s in enumerate(names):
        if s == "motslam::System::step" or s.startswith("motslam::System::step("):
            return _short(names[i - 1]) if i > 0 else "System::step itself"
    outer = [s for s in names if s.startswith("motslam::")]
    return _short(outer[-1]) + " [worker thread]" if outer else "?"


def _short(sym: str) -> str:
    """A symbol without its argument list."""
    depth, out = 0, list[str]()
    for ch in sym:
        if ch == "(" and depth == 0 and out and out[-1] != "(":
            break
        out.append(ch)
    return "".join(out)


def main() -> None:
    """Parse the arguments, read the samples and print the tables."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("script", type=Path, help="perf script -F tid,period,ip,sym,dso output")
    parser.add_argument("--exclude", action="append", default=None, help="regex on a frame")
    parser.add_argument("--top", type=int, default=25)
    args = parser.parse_args()
    exclude = [re.compile(p) for p in (args.exclude or [r"LocalMapper::process"])]

    by_stage: Counter[str] = Counter()
    by_dso: Counter[str] = Counter()
    by_leaf: Counter[str] = Counter()
    inclusive: Counter[str] = Counter()
    total = kept = 0
    for period, frames in samples(args.script):
        total += period
        if not any(s.startswith("motslam::") for s, _ in frames):
            continue
        if any(p.search(s) for s, _ in frames for p in exclude):
            continue
        kept += period
        by_stage[stage_of(frames)] += period
        by_dso[frames[0][1]] += period
        by_leaf[f"{_short(frames[0][0])} ({frames[0][1]})"] += period
        for name in {_short(s) for s, _ in frames if s.startswith("motslam::")}:
            inclusive[name] += period
    if kept == 0:
        raise SystemExit("no engine samples: was perf run with --call-graph dwarf?")
    print(
        f"engine samples kept: {100 * kept / total:.1f} % of all (the rest: excluded or "
        "outside the engine)"
    )
    for title, counter, top in (
        ("stage (child of System::step)", by_stage, args.top),
        ("shared object of the leaf", by_dso, 12),
        ("leaf function", by_leaf, args.top),
        ("engine function, inclusive (itself and what it calls)", inclusive, args.top),
    ):
        print(f"\n| {title} | % of engine samples |\n|---|---|")
        for name, n in counter.most_common(top):
            print(f"| `{name}` | {100 * n / kept:.1f} |")


if __name__ == "__main__":
    main()
