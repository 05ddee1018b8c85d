#!/usr/bin/env bash
# The whole test suite on Mesa's lavapipe with the Khronos validation layers on; any
# validation message fails the test that caused it. Installs what it needs (ci/setup.sh).
set -euo pipefail
cd "$(dirname "$0")/.."

ci/setup.sh
# Mitsuba 3, the peer the path tracer is checked against (tests/peer_mitsuba.rs), unless
# its tests are skipped explicitly.
if [ "${RADIORAY_SKIP_MITSUBA_TESTS:-0}" != 1 ]; then
  ci/mitsuba_setup.sh
fi

# Force the software driver, so results do not depend on which GPU the machine has.
icd=$(ls /usr/share/vulkan/icd.d/lvp_icd*.json 2>/dev/null | head -n 1 || true)
if [ -z "$icd" ]; then
  echo "ci/test.sh: lavapipe's ICD file is missing (/usr/share/vulkan/icd.d/lvp_icd*.json); run ci/setup.sh" >&2
  exit 1
fi
export VK_ICD_FILENAMES="$icd"
export VK_DRIVER_FILES="$icd"
export RADIORAY_VALIDATION=1
# Keep the pipeline cache inside the build tree, not in the user's home.
export RADIORAY_CACHE_DIR="$PWD/target/radioray-cache"
# tests/view.rs starts its own Xvfb for `radioray view` windows (ci/setup.sh installs it).
command -v Xvfb >/dev/null || { echo "ci/test.sh: Xvfb is missing; run ci/setup.sh (Debian package xvfb)" >&2; exit 1; }

cargo build --locked --all-targets
cargo test --locked --no-fail-fast "$@"

# The render farm through a real single-node Slurm (installs slurm-wlm and munge if missing).
if [ $# -eq 0 ]; then
  ci/slurm/test.sh
else
  echo "ci/test.sh: arguments given (a filtered run): the Slurm test runs only with none"
fi
