#!/usr/bin/env bash
# Set up taichi_dem on a fresh Debian machine: system libraries for headless
# rendering (Mesa EGL), Xvfb and Chromium for the interactive-view tests, then the
# package itself with its test extras.  Safe to run again.
set -euo pipefail
cd "$(dirname "$0")/.."
SYSTEM_PACKAGES="libegl1 libegl-mesa0 libgl1 libgl1-mesa-dri libglx-mesa0 libxrender1 libxt6 xvfb xauth chromium"
if command -v apt-get >/dev/null 2>&1; then
  missing=""
  for p in $SYSTEM_PACKAGES; do dpkg -s "$p" >/dev/null 2>&1 || missing="$missing $p"; done
  if [ -n "$missing" ]; then
    SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
    $SUDO apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends $missing >/dev/null
  fi
fi
python3 -m pip install -q -e '.[test]'
