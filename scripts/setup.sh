#!/usr/bin/env bash
# Set up taichi_dem on a fresh machine, in a virtual environment in the checkout
# (.venv/), so that a stock distribution Python (PEP 668 "externally managed") works:
#   - on Debian or Ubuntu: system libraries for headless rendering (Mesa EGL), Xvfb
#     and Chromium for the interactive-view tests, and python3-venv where the
#     distribution's Python lacks it;
#   - .venv/ created with the first Python 3.10+ found (python3, python3.13 ... 3.10);
#   - the package and its test extras installed into it (editable);
#   - Taichi's kernel cache pointed at .cache/taichi (runtime.py) and warmed.
# Safe to run again: each part is skipped when already done.
set -euo pipefail
cd "$(dirname "$0")/.."
SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
apt_install() {
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "$@" >/dev/null
}

PYTHON=""
for candidate in python3 python3.13 python3.12 python3.11 python3.10; do
  if command -v "$candidate" >/dev/null 2>&1 &&
     "$candidate" -c 'import sys; sys.exit(sys.version_info < (3, 10))' 2>/dev/null; then
    PYTHON="$candidate"; break
  fi
done
if [ -z "$PYTHON" ]; then
  echo "setup: no Python 3.10 or newer found; install one (e.g. apt-get install python3)" >&2
  exit 2
fi

if command -v apt-get >/dev/null 2>&1; then
  SYSTEM_PACKAGES="libegl1 libegl-mesa0 libgl1 libgl1-mesa-dri libglx-mesa0 libxrender1 libxt6 xvfb xauth chromium"
  missing=""
  for p in $SYSTEM_PACKAGES; do dpkg -s "$p" >/dev/null 2>&1 || missing="$missing $p"; done
  # The distribution's Python ships venv and ensurepip separately (python3.X-venv).
  if [ ! -x .venv/bin/python ] && ! "$PYTHON" -c 'import venv, ensurepip' >/dev/null 2>&1; then
    version=$("$PYTHON" -c 'import sys; print(f"{sys.version_info[0]}.{sys.version_info[1]}")')
    missing="$missing python${version}-venv"
  fi
  if [ -n "$missing" ]; then
    # shellcheck disable=SC2086
    apt_install $missing
  fi
fi

if [ ! -x .venv/bin/python ]; then
  "$PYTHON" -m venv .venv
fi
export PIP_DISABLE_PIP_VERSION_CHECK=1 PIP_ROOT_USER_ACTION=ignore
.venv/bin/python -m pip install -q -e '.[test]'
# Compile the step's kernels once into the project's cache, so the first run is warm.
.venv/bin/python -m taichi_dem warm-cache >/dev/null 2>&1 || echo "setup: warning: kernel cache not warmed" >&2
