#!/usr/bin/env bash
# Renders the converged Mitsuba 3 references of the shipped scenes into
# target/mitsuba-references/ (or $1), at the sizes and spp `radioray bench` uses
# (src/bench/presets.rs: quick 64 wide and stress 48 wide at 16384 spp, full 256 wide at
# 8192 spp), so the bench judges against them. References already there are kept: the
# cache key (ci/mitsuba/radioray_mitsuba.py) covers the exported scene, size, spp, seed,
# Mitsuba's version and variant. No Vulkan device is needed.
#
#   ci/mitsuba_references.sh [CACHE] [PRESET...]     presets: quick stress full (default: all)
#
# The full preset is the Cornell box, scenes/*.toml and scenes/paper/*.toml at 256²:
# a few minutes per scene on 2 cores (llvm_ad_rgb).
set -euo pipefail
cd "$(dirname "$0")/.."
cache="${1:-target/mitsuba-references}"
shift || true
presets=("$@")
[ ${#presets[@]} -gt 0 ] || presets=(quick stress full)

ci/mitsuba_setup.sh
cargo build --release --locked
bin=target/release/radioray
for p in "${presets[@]}"; do
  case "$p" in
    full)
      scenes=(builtin)
      for f in scenes/*.toml scenes/paper/*.toml; do [ "$f" = scenes/cornell.toml ] || scenes+=("$f"); done
      "$bin" bench --preset full --part mitsuba --mitsuba-cache "$cache" --out target/bench-full --scene "${scenes[@]}" ;;
    quick) "$bin" bench --preset quick --part mitsuba --mitsuba-cache "$cache" --out target/bench ;;
    stress) "$bin" bench --preset stress --part mitsuba --mitsuba-cache "$cache" --out target/bench-stress ;;
    *) echo "ci/mitsuba_references.sh: unknown preset '$p' (quick, stress, full)" >&2; exit 1 ;;
  esac
done
echo "ci/mitsuba_references.sh: references in $cache"
