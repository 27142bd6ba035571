#!/usr/bin/env bash
# README command #2: set up the environment (idempotent) and run lint + the test suite.
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/install.sh
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-1}
echo "[tests] ruff check"
.venv/bin/ruff check ctrl_plugin tools tests configs benchmarks
echo "[tests] pytest"
.venv/bin/python -m pytest -q "$@"
