#!/usr/bin/env bash
# Installs everything motslam needs on a fresh Debian machine: the C++ libraries from
# Debian's packages, a virtual environment in .venv, and the package itself.
#   scripts/install.sh          the package, its runtime dependencies, video input (PyAV) and
#                               COCO masks (pycocotools)
#   scripts/install.sh --dev    also the test tools, the neural-network stack (torch, ONNX
#                               Runtime) and Ray
#                               (the benchmark suite, `motslam suite`)
set -euo pipefail
cd "$(dirname "$0")/.."
# ccache (CMakeLists.txt compiles through it when installed) keys on paths relative to the
# checkout, so a fresh clone reuses what an earlier clone compiled.
export CCACHE_BASEDIR="$PWD" CCACHE_NOHASHDIR=true

extras="[video,coco]"
build_options=()
if [[ "${1:-}" == "--dev" ]]; then
  extras="[video,coco,neural,onnx,viz,suite,test]"
  # The C++ tests are built with the extension, in one fixed folder (build/release), so that
  # scripts/test.sh runs them without compiling the engine a second time.
  build_options=(-C build-dir=build/release -C cmake.define.MOTSLAM_BUILD_TESTS=ON)
fi

apt_packages=(
  g++ pkg-config python3-venv python3-dev
  libeigen3-dev libceres-dev libgtest-dev
  libopencv-core-dev libopencv-imgproc-dev libopencv-features2d-dev
  libopencv-calib3d-dev libopencv-imgcodecs-dev
  libegl1 libegl-mesa0 libgl1
)
# ccache: the test scripts' three builds (release, ASan, TSan) in a fresh clone come from it.
if [[ "${1:-}" == "--dev" ]]; then apt_packages+=(ccache); fi
missing=()
for p in "${apt_packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if (( ${#missing[@]} )); then
  sudo_cmd=""; [[ $(id -u) -ne 0 ]] && sudo_cmd="sudo"
  echo "installing Debian packages: ${missing[*]}"
  $sudo_cmd apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo_cmd apt-get install -y -qq "${missing[@]}"
fi

python=${PYTHON:-python3}
[[ -x .venv/bin/python ]] || "$python" -m venv .venv
.venv/bin/python -m pip install -q --upgrade pip
# The build runs without isolation so that the cached build folder (build/) is reused.
.venv/bin/python -m pip install -q "scikit-build-core>=0.10" "pybind11>=2.12" ninja cmake
# constraints.txt pins every package to the versions tested together on these machines.
.venv/bin/python -m pip install -q --no-build-isolation -c constraints.txt \
  "${build_options[@]}" ".${extras}"
# TrackEval (HOTA in `motslam eval`) without its declared dependencies: its wheel asks for the
# GUI build of OpenCV beside motslam's headless one, and its KITTI code needs only numpy and
# scipy. So it is not in pyproject.toml's dependencies; constraints.txt pins it.
.venv/bin/python -m pip install -q --no-deps -c constraints.txt trackeval
echo "motslam installed in $(pwd)/.venv"
