#!/usr/bin/env bash
# Installs, idempotently, what the Mitsuba 3 scripts of ci/mitsuba/ need: Python with the
# PyPI packages `mitsuba` (pinned below) and `numpy`, and libLLVM for Mitsuba's
# llvm_ad_rgb variant (Debian's libllvm19; without it the scripts fall back to scalar_rgb
# and say so).
#
# Python: the first of $RADIORAY_MITSUBA_PYTHON, target/mitsuba-venv/bin/python, python3
# that already imports mitsuba $MITSUBA_VERSION and numpy is used as it is; otherwise a
# virtual environment is made in target/mitsuba-venv and the packages installed there with
# pip. radioray (the bench, the tests) looks for the interpreter in the same order.
set -euo pipefail
cd "$(dirname "$0")/.."

MITSUBA_VERSION=3.9.1
venv=target/mitsuba-venv

has_mitsuba() {
  "$1" -c "import mitsuba, numpy, sys; sys.exit(mitsuba.__version__ != '$MITSUBA_VERSION')" 2>/dev/null
}

sudo=""
if [ "$(id -u)" -ne 0 ] && command -v sudo >/dev/null; then sudo="sudo"; fi
apt_install() {
  if ! command -v apt-get >/dev/null; then
    echo "ci/mitsuba_setup.sh: no apt-get here; install $* by hand" >&2
    return 1
  fi
  if [ "$(id -u)" -ne 0 ] && [ -z "$sudo" ]; then
    echo "ci/mitsuba_setup.sh: run as root or install sudo to install $*" >&2
    return 1
  fi
  echo "ci/mitsuba_setup.sh: installing $* (apt)"
  DEBIAN_FRONTEND=noninteractive $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "$@" >/dev/null
}

python=""
for candidate in "${RADIORAY_MITSUBA_PYTHON:-}" "$venv/bin/python" python3; do
  [ -n "$candidate" ] || continue
  command -v "$candidate" >/dev/null || [ -x "$candidate" ] || continue
  if has_mitsuba "$candidate"; then python="$candidate"; break; fi
done

if [ -z "$python" ]; then
  command -v python3 >/dev/null || apt_install python3
  if ! python3 -c "import venv, ensurepip" 2>/dev/null; then apt_install python3-venv; fi
  echo "ci/mitsuba_setup.sh: making $venv with mitsuba==$MITSUBA_VERSION and numpy (pip)"
  python3 -m venv "$venv"
  "$venv/bin/python" -m pip install --quiet --disable-pip-version-check "mitsuba==$MITSUBA_VERSION" numpy
  python="$venv/bin/python"
  has_mitsuba "$python" || { echo "ci/mitsuba_setup.sh: $python still cannot import mitsuba $MITSUBA_VERSION" >&2; exit 1; }
fi

# libLLVM for llvm_ad_rgb: the paths radioray_mitsuba.py tries (Debian's libllvm19 first).
llvm=$("$python" -c "import sys; sys.path.insert(0, 'ci/mitsuba'); import os, radioray_mitsuba as r; print(next((p for p in [os.environ.get('DRJIT_LIBLLVM_PATH', '')] + r.LLVM_CANDIDATES if p and os.path.exists(p)), ''))")
if [ -z "$llvm" ]; then
  if [ -r /etc/os-release ] && grep -qi debian /etc/os-release && apt_install libllvm19; then :; else
    echo "ci/mitsuba_setup.sh: no libLLVM found; Mitsuba will run its scalar_rgb variant" >&2
  fi
fi

variant=$("$python" -c "import sys; sys.path.insert(0, 'ci/mitsuba'); import radioray_mitsuba as r; print(r.import_mitsuba()[1])")
echo "ci/mitsuba_setup.sh: Mitsuba $MITSUBA_VERSION with $python, variant $variant"
