#!/usr/bin/env bash
# The default suite's work done the way it was done before `motslam suite`: the example
# scripts and `motslam run`, one after another (docs/experiments.md, "The benchmark suite").
#   bash benchmarks/suite_serial_baseline.sh [WORKDIR]
# Prints the wall time of each step and the total. The scripts render their own inputs (the
# two example scripts each render the synthetic sequences once); mono runs on the objects
# script's renders.
set -euo pipefail
cd "$(dirname "$0")/.."
work=${1:-/tmp/motslam_suite_baseline}
py=${PYTHON:-.venv/bin/python}
rm -rf "$work"; mkdir -p "$work"
total=0
step() {  # step NAME COMMAND...: run it, print its wall time
  local name=$1; shift
  local t0; t0=$(date +%s.%N)
  "$@" > "$work/$name.log" 2>&1
  local dt; dt=$(echo "$(date +%s.%N) - $t0" | bc)
  total=$(echo "$total + $dt" | bc)
  printf '%-28s %8.1f s\n' "$name" "$dt"
}
step modes_rgbd_motslam "$py" examples/eval_motslam_vs_rgbd.py --scenarios urban parked highway \
  --seeds 0 1 2 --frames 40 --workdir "$work/modes"
step objects_oracle "$py" examples/eval_objects.py --scenarios urban parked highway \
  --seeds 0 1 2 --frames 40 --workdir "$work/objects"
step objects_replay_0003 "$py" examples/eval_objects.py --scenarios --replay 0003 \
  --replay-frames 144 --detector pointrcnn --workdir "$work/objects"
mono() {
  for seq in "$work"/objects/*_1242x375; do
    fe=none
    "$py" -m motslam.cli run "$seq" --mode mono --frontend "$fe" --out "$work/mono/$(basename "$seq")" --quiet
  done
  seq=$(ls -d "$work"/objects/replay_0003_*)
  "$py" -m motslam.cli run "$seq" --mode rgbd --frontend precomputed --out "$work/rgbd_replay" --quiet
}
step mono_and_replay_rgbd mono
printf '%-28s %8.1f s\n' total "$total"
