#!/usr/bin/env bash
# The quick benchmark: builds release and runs `radioray bench --preset quick --out target/bench`
# (bench.csv, <scene>-<metric>.png, pareto.md, throughput.csv and its charts; references are
# cached in target/bench/references/). Not part of the test suite; no timing is ever judged.
# Extra arguments go to `radioray bench` and replace the defaults they name, e.g.
#   ci/bench.sh --preset full --out target/bench-full
set -euo pipefail
cd "$(dirname "$0")/.."

ci/setup.sh

# The charts' font (radioray loads it at run time).
if [ ! -f /usr/share/fonts/truetype/dejavu/DejaVuSans.ttf ]; then
  sudo=""
  if [ "$(id -u)" -ne 0 ]; then
    command -v sudo >/dev/null || { echo "ci/bench.sh: run as root or install sudo to install fonts-dejavu-core" >&2; exit 1; }
    sudo="sudo"
  fi
  echo "ci/bench.sh: installing fonts-dejavu-core"
  export DEBIAN_FRONTEND=noninteractive
  $sudo apt-get update -qq
  $sudo apt-get install -y -qq --no-install-recommends fonts-dejavu-core >/dev/null
fi

# Keep the pipeline cache inside the build tree, not in the user's home.
export RADIORAY_CACHE_DIR="$PWD/target/radioray-cache"

cargo build --release --locked
started=$(date +%s)
args=("$@")
[[ " $* " == *" --preset"* ]] || args=(--preset quick "${args[@]}")
[[ " $* " == *" --out"* ]] || args=(--out target/bench "${args[@]}")
"${CARGO_TARGET_DIR:-target}/release/radioray" bench "${args[@]}"
echo "ci/bench.sh: $(( $(date +%s) - started )) s"
