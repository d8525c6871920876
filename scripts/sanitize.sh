#!/usr/bin/env bash
# The C++ tests and a short Python session under AddressSanitizer + UndefinedBehaviorSanitizer.
#
# One build folder (build/asan, or $MOTSLAM_ASAN_BUILD) holds both the GoogleTest binary and a
# sanitized copy of the extension motslam._core (CMake option MOTSLAM_SANITIZE: -fsanitize=
# address,undefined -fno-omit-frame-pointer), so the engine library is compiled once. The
# normal editable install is not touched: the Python part loads build/asan/_core*.so in place
# of motslam._core (the rest of motslam is the source tree), with the ASan runtime preloaded
# into the unsanitized interpreter and leak detection off there (CPython keeps its objects to
# the end). Any sanitizer report stops the run with a non-zero status.
#
# Usage: bash scripts/sanitize.sh
#        MOTSLAM_FUZZ_EXAMPLES=10 bash scripts/sanitize.sh   (fuzz examples per property)
# The first build is the long part (the whole engine and its tests, with instrumentation);
# later runs rebuild only what changed.
set -euo pipefail
cd "$(dirname "$0")/.."
# ccache (CMakeLists.txt compiles through it when installed) keys on paths relative to the
# checkout, so a fresh clone reuses what an earlier clone compiled.
export CCACHE_BASEDIR="$PWD" CCACHE_NOHASHDIR=true
start=$SECONDS
build=${MOTSLAM_ASAN_BUILD:-build/asan}
py=.venv/bin/python
jobs=$(nproc)
stage() { echo "== sanitize: $* ($((SECONDS - start)) s)"; }

stage "configure and build in $build"
# -O1 -g1: stack traces with file and line (line tables only, a far smaller compile than full
# debug information), a faster compile than -O3; NDEBUG as in the release build.
# No LTO for the extension (pybind11 adds it by default): it only slows the build here.
.venv/bin/cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1 -DNDEBUG" \
  -DCMAKE_INTERPROCEDURAL_OPTIMIZATION=OFF \
  -DMOTSLAM_SANITIZE=ON -DMOTSLAM_BUILD_TESTS=ON -DMOTSLAM_BUILD_PYTHON=ON \
  -DPython_EXECUTABLE="$PWD/$py" -Dpybind11_DIR="$("$py" -m pybind11 --cmakedir)" >/dev/null
.venv/bin/cmake --build "$build" -j "$jobs"

# halt_on_error: the first report fails the test (UBSan would otherwise print and go on).
export ASAN_OPTIONS=halt_on_error=1:abort_on_error=1:detect_leaks=1:detect_stack_use_after_return=1:strict_string_checks=1:check_initialization_order=1
export UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1:report_error_type=1

stage "C++ tests (ctest) under ASan+UBSan"
.venv/bin/ctest --test-dir "$build" --output-on-failure -j "$jobs"

core=$(ls "$build"/_core*.so)
stage "Python session with $core"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
# The synthetic sequence is rendered by an ordinary interpreter: the software OpenGL renderer
# (llvmpipe, a JIT) is not what is under test and is not sanitized.
"$py" -c "import sys; from motslam.sim import generate; generate('static', sys.argv[1], frames=8, width=320, height=96)" "$tmp/seq"

cat >"$tmp/asan_session.py" <<'EOF'
"""Loads the sanitized extension as motslam._core, then exercises it."""

import importlib.util
import sys

core_path, seq_dir = sys.argv[1], sys.argv[2]
spec = importlib.util.spec_from_file_location("motslam._core", core_path)
assert spec is not None and spec.loader is not None
core = importlib.util.module_from_spec(spec)
spec.loader.exec_module(core)
sys.modules["motslam._core"] = core

import numpy as np  # noqa: E402

import motslam  # noqa: E402
from motslam import _core  # noqa: E402
from motslam.data import Sequence  # noqa: E402
from motslam.frontends import OracleFrontend  # noqa: E402

assert _core.__file__ == core_path, _core.__file__
seq = Sequence(seq_dir)
K = seq.K
w, h = seq.image_size
camera = _core.PinholeCamera(K[0, 0], K[1, 1], K[0, 2], K[1, 2], w, h)
config = _core.Config(camera=camera, init_min_depth_features=100)  # 320 x 96: few keypoints
system = motslam.System(config)
frontend = OracleFrontend(seq)
states = []
for i in range(len(frontend)):
    frame = frontend[i]
    # A rejected call before each frame exercises the error path (state unchanged).
    try:
        system._engine.step(frame.image[:, :-1])
    except ValueError:
        pass
    else:
        raise AssertionError("a wrong-size image was accepted")
    states.append(system.step(frame).tracking_state)
times, poses = system.trajectory()
assert np.all(np.isfinite(poses)), "non-finite trajectory"
assert states.count("ok") >= len(states) - 1, f"the session did not track: {states}"
orb = _core.OrbExtractor(n_features=500)
feats = orb.extract(seq.image(0))
_core.match_descriptors(feats.descriptors, feats.descriptors)
boxes = np.array([[2.0, 1.5, 15.0, 1.5, 1.6, 3.9, 0.3], [np.nan] * 7])
_core.project_box3d(boxes, config.camera)
_core.box3d_to_pose(boxes)
print(f"asan session: {len(states)} frames, states {states}, {len(times)} poses, "
      f"{system.num_keyframes} keyframes, {len(feats)} ORB features")
EOF

# libstdc++ is preloaded too: the interpreter does not link it, and ASan's __cxa_throw
# interceptor must find it at start-up (else "CHECK failed: real___cxa_throw" on a C++ throw).
asan_rt="$(gcc -print-file-name=libasan.so) $(gcc -print-file-name=libstdc++.so)"
py_asan() {
  LD_PRELOAD="$asan_rt" ASAN_OPTIONS="${ASAN_OPTIONS/detect_leaks=1/detect_leaks=0}" "$py" "$@"
}
py_asan "$tmp/asan_session.py" "$PWD/$core" "$tmp/seq"

stage "Python fuzz tests with the sanitized extension"
cat >"$tmp/asan_pytest.py" <<'EOF'
"""pytest with the sanitized extension loaded as motslam._core."""

import importlib.util
import sys

spec = importlib.util.spec_from_file_location("motslam._core", sys.argv[1])
assert spec is not None and spec.loader is not None
core = importlib.util.module_from_spec(spec)
spec.loader.exec_module(core)
sys.modules["motslam._core"] = core

import pytest  # noqa: E402

print(f"pytest with {core.__file__}")
sys.exit(pytest.main(["-q", "-s", "-p", "no:cacheprovider", *sys.argv[2:]]))
EOF
# (test_validation_system.py is left out: it renders a sequence in-process; the session above
# runs the same System.step path on a rendered sequence.)
MOTSLAM_FUZZ_EXAMPLES=${MOTSLAM_FUZZ_EXAMPLES:-8} py_asan "$tmp/asan_pytest.py" "$PWD/$core" \
  tests/python/test_fuzz_*.py tests/python/test_validation_frame.py \
  tests/python/test_validation_config.py

echo "sanitize: OK: C++ tests (ctest), the Python session and the fuzz tests ran clean" \
  "under ASan+UBSan in $((SECONDS - start)) s"
