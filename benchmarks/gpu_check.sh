#!/usr/bin/env bash
# The GPU check of docs/gpu.md in one command (under 8 minutes on a GPU machine):
#   bash benchmarks/gpu_check.sh [OUT] [--only STEP ...] [--limit-scale X] [--self-check] [--list]
# Figures go to OUT (else $GPU_CHECK_OUT, else $OUT, else ./gpu_check_out) as
# gpu_check.json; benchmarks/gpu_check.py says what each step runs and its time limit.
# Uses the checkout's .venv (scripts/setup.sh), else python3 and taichi-dem on PATH.
set -uo pipefail
cd "$(dirname "$0")/.."
PY=.venv/bin/python
[ -x "$PY" ] || PY=python3
exec "$PY" benchmarks/gpu_check.py "$@"
