#!/usr/bin/env bash
# The threaded local mapping (Config.mapping "thread") under ThreadSanitizer: the engine and the
# GoogleTest files of the mapping thread (tests/cpp/slam/test_mapping_thread.cc: tracking, BAs
# interrupted by new keyframes, save while busy, destruction mid-BA, a concurrent reader) and of
# the extractor's helper threads (tests/cpp/features/test_worker_threads.cc), built
# with -fsanitize=thread in build/tsan (or $MOTSLAM_TSAN_BUILD). Only that test target is built,
# not the Python extension nor the other tests, to keep the stage short. Any report fails it.
#
# Usage: bash scripts/tsan.sh
set -euo pipefail
cd "$(dirname "$0")/.."
# ccache (CMakeLists.txt compiles through it when installed) keys on paths relative to the
# checkout, so a fresh clone reuses what an earlier clone compiled.
export CCACHE_BASEDIR="$PWD" CCACHE_NOHASHDIR=true
start=$SECONDS
build=${MOTSLAM_TSAN_BUILD:-build/tsan}
jobs=$(nproc)
stage() { echo "== tsan: $* ($((SECONDS - start)) s)"; }

stage "configure and build motslam_tsan_tests in $build"
# -O1 -g1 as scripts/sanitize.sh: file and line in the reports, a short compile.
.venv/bin/cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1 -DNDEBUG" \
  -DMOTSLAM_SANITIZE_THREAD=ON -DMOTSLAM_BUILD_TESTS=ON -DMOTSLAM_BUILD_PYTHON=OFF >/dev/null
.venv/bin/cmake --build "$build" -j "$jobs" --target motslam_tsan_tests

stage "the mapping-thread tests under ThreadSanitizer"
# halt_on_error: the first report fails the run; exitcode 66 tells it from a failed test.
TSAN_OPTIONS="halt_on_error=1:exitcode=66:second_deadlock_stack=1" "$build/motslam_tsan_tests"

echo "tsan: OK: the mapping-thread tests ran clean under ThreadSanitizer in $((SECONDS - start)) s"
