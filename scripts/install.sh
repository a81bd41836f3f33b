#!/usr/bin/env bash
# One install script for the README commands and CI: system libraries, a virtual environment in .venv,
# the pinned CPU torch, and this package with its test extras. Safe to run again (it skips what is done).
set -euo pipefail
cd "$(dirname "$0")/.."
VENV="${ASYNCSCAN_VENV:-.venv}"

need_apt=()
dpkg -s libusb-1.0-0 >/dev/null 2>&1 || need_apt+=(libusb-1.0-0)
dpkg -s libgomp1 >/dev/null 2>&1 || need_apt+=(libgomp1)
# headless Chromium and its WebDriver for the web monitor's browser test (ASYNCSCAN_BROWSER=0 skips them)
if [ "${ASYNCSCAN_BROWSER:-1}" != "0" ]; then
  dpkg -s chromium >/dev/null 2>&1 || need_apt+=(chromium)
  dpkg -s chromium-driver >/dev/null 2>&1 || need_apt+=(chromium-driver)
fi
if [ ${#need_apt[@]} -gt 0 ]; then
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "${need_apt[@]}"
fi

if [ ! -x "$VENV/bin/python" ]; then
  python3 -m venv "$VENV"
fi
PY="$VENV/bin/python"
"$PY" -m pip install -q --upgrade pip setuptools wheel
# torch first and pinned: an unpinned torch pulls a multi-GB CUDA build.
"$PY" -m pip install -q "torch==2.13.0"
"$PY" -m pip install -q -e ".[test]"
echo "asyncscan installed in $VENV"
