#!/usr/bin/env bash
# Installs heronav for development into the active Python environment (a venv is recommended).
#
# torch is installed first as the CPU build 2.13.0, so that the `torch>=2.2` range of the
# package is already met and pip does not pull a multi-GB CUDA build. pyrvo (RVO2's C++ through
# pybind11) is a test-only oracle; it is installed with --no-deps because its metadata drags in
# an unrelated simulator. Where no wheel exists, the RVO2 agreement tests skip.
set -euo pipefail
cd "$(dirname "$0")/.."
python -m pip install --upgrade pip
python -m pip install "torch==2.13.0"
python -m pip install -e ".[dev,ray]"
python -m pip install --no-deps "pyrvo==0.4.3" || echo "pyrvo wheel unavailable: RVO2 agreement tests will skip"
