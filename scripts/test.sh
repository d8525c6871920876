#!/usr/bin/env bash
# Installs motslam with its test tools, then runs every test: C++ (ctest) and Python (pytest).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install.sh --dev

# install.sh --dev built the GoogleTest binary beside the extension, in build/release.
.venv/bin/ctest --test-dir build/release --output-on-failure -j "$(nproc)"

# One pytest worker per core (pytest-xdist); a file's tests stay on one worker, so its
# module fixtures are made once.
.venv/bin/python -m pytest tests/python -n "$(nproc)" --dist loadfile "$@"

# Lint, format and types of the Python side.
.venv/bin/ruff check python tests examples benchmarks
.venv/bin/ruff format --check python tests examples benchmarks
.venv/bin/mypy python/motslam
# The checked-in type stub of the extension matches the extension.
bash scripts/stubs.sh --check
