#!/usr/bin/env bash
# The whole test suite on Mesa's lavapipe with the Khronos validation layers on; any
# validation message fails the test that caused it. Installs what it needs (ci/setup.sh).
set -euo pipefail
cd "$(dirname "$0")/.."

# Switches that make tests pass without testing are errors under CI (.ci/run exports
# CI=true; tests/common/mod.rs refuses them too, as its one skip guard): here they fail
# before anything is installed or built.
skip_switches="RADIORAY_SKIP_GPU_TESTS RADIORAY_SKIP_MITSUBA_TESTS RADIORAY_SKIP_RAYQUERY_TESTS"
if [ -n "${CI:-}" ] && [ "${CI}" != false ] && [ "${CI}" != 0 ]; then
  for v in RADIORAY_BLESS $skip_switches; do
    if [ "${!v:-0}" = 1 ]; then
      echo "ci/test.sh: $v=1 under CI=$CI would make tests pass without testing; unset it" >&2
      exit 1
    fi
  done
fi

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
# tests/view.rs starts its own Xvfb for `radioray view` windows and types keys with xdotool
# (ci/setup.sh installs both).
command -v Xvfb >/dev/null || { echo "ci/test.sh: Xvfb is missing; run ci/setup.sh (Debian package xvfb)" >&2; exit 1; }
command -v xdotool >/dev/null || { echo "ci/test.sh: xdotool is missing; run ci/setup.sh (Debian package xdotool)" >&2; exit 1; }

# The suite must not change the repository: no golden rewritten, no cache or image written
# beside a scene. The state before the run is compared with the state after it.
# *.rrcache is git-ignored, so the ignored files under scenes/ are listed too.
tree_state() {
  git status --porcelain --untracked-files=all 2>/dev/null || true
  git ls-files --others --ignored --exclude-standard -- scenes 2>/dev/null | sed 's/^/ignored: /' || true
}
# A clean build of every target takes ~2.5 GB under target/ (measured: debug 2.3 GB, the Mitsuba
# venv 0.3 GB); a full disk shows up as a linker crash (SIGBUS), so say it plainly first.
mkdir -p target
free_kb=$(df -Pk target | awk 'NR == 2 { print $4 }')
if [ -n "$free_kb" ] && [ "$free_kb" -lt $((4 * 1024 * 1024)) ]; then
  echo "ci/test.sh: only $((free_kb / 1024)) MiB free under target/; the build and tests need about 4 GiB (cargo clean, or free space)" >&2
  exit 1
fi

before=$(tree_state)
# The Mitsuba references the tests ask for (tests/peer_mitsuba.rs reads those the repository
# ships, ci/mitsuba/references): checked after the run, so no stale one stays shipped.
export RADIORAY_MITSUBA_KEY_LOG="$PWD/target/tmp/mitsuba-keys.txt"
mkdir -p target/tmp
rm -f "$RADIORAY_MITSUBA_KEY_LOG"
# Every skipped test is a line here (tests/common/mod.rs, `skipped`): counted in the summary.
skipped_log=target/tmp/skipped-tests.txt
rm -f "$skipped_log"

# The committed meshes of the shipped scenes are what their script writes.
python3 ci/mesh/shipped.py --check
cargo build --locked --all-targets
# Formatting (rustfmt.toml) and lints: every warning fails (the allowed ones are listed, with their reasons, in Cargo.toml).
cargo fmt --version >/dev/null 2>&1 || { echo "ci/test.sh: rustfmt is missing: rustup component add rustfmt" >&2; exit 1; }
cargo fmt --check || { echo "ci/test.sh: the code is not formatted: run cargo fmt" >&2; exit 1; }
cargo clippy --version >/dev/null 2>&1 || { echo "ci/test.sh: clippy is missing: rustup component add clippy" >&2; exit 1; }
cargo clippy --locked --all-targets --quiet -- -D warnings
# The library's documentation without a warning (a broken intra-doc link, public docs linking a
# private item): seconds, on clippy's build.
RUSTDOCFLAGS="-D warnings" cargo doc --locked --no-deps --lib --quiet
status=0
cargo test --locked --no-fail-fast "$@" || status=$?

if [ $# -eq 0 ]; then
  # Synchronization validation (hazards between commands; Debian 12's layers take the
  # feature from VK_LAYER_ENABLES, ':'-separated) over the tests that run every pass, the
  # viewer's windows (view_present), and every kernel once at 8x8 with both traversals
  # (tests/validation_guard.rs, kernels_*), and GPU-assisted validation (bounds of every
  # buffer access in the shaders) over every kernel too: the kernels_* tests but `face` and
  # `gather` (pass-2 variants of the same kernel: `patch` and `vertex` hold the face term's
  # reads and the interpolation of the sample points, the vertex gather kernel the gather's
  # rays; the two cost 260 of 750 s under it), the ray-query probe
  # (tests/rayquery.rs), pass 1, the reduction and pass 2 with a texture, and the viewer's
  # present kernel. Instrumented pipelines take 20-90 s each to compile on lavapipe (the
  # first dispatch compiles; Mesa's shader cache keeps them for the next process), so the
  # kernels are one test each, run side by side. Each run starts with its canary: a
  # deliberate hazard, a deliberate out-of-bounds access, which the layer feature must
  # report (else it is not on and the run would prove nothing). Any other message fails
  # the test that caused it, as in the run above.
  sync=VK_VALIDATION_FEATURE_ENABLE_SYNCHRONIZATION_VALIDATION_EXT
  gpu_av=VK_VALIDATION_FEATURE_ENABLE_GPU_ASSISTED_EXT
  VK_LAYER_ENABLES=$sync cargo test --locked --test validation_guard -- --ignored --exact \
    canary_synchronization_validation_reports_a_hazard || status=$?
  VK_LAYER_ENABLES=$sync cargo test --locked --no-fail-fast --test shading --test pass1_reduction_cache \
    --test radiosity --test texture --test indirect_variants --test path_reference --test cli --test view \
    --test validation_guard || status=$?
  VK_LAYER_ENABLES=$gpu_av cargo test --locked --test validation_guard -- --ignored --exact \
    canary_gpu_assisted_validation_reports_an_out_of_bounds_access || status=$?
  VK_LAYER_ENABLES=$gpu_av cargo test --locked --no-fail-fast --test validation_guard kernels_ -- \
    --skip _face --skip _gather || status=$?
  VK_LAYER_ENABLES=$gpu_av cargo test --locked --test rayquery ray_query_coplanar_emitter_wins || status=$?
  VK_LAYER_ENABLES=$gpu_av cargo test --locked --no-fail-fast --test texture || status=$?
  # The viewer's present kernel (view_present) in one window: 8 s under it (the whole of
  # tests/view.rs, 123 s).
  VK_LAYER_ENABLES=$gpu_av cargo test --locked --test view accumulated_frames || status=$?
fi

if [ $# -eq 0 ] && [ "${RADIORAY_SKIP_MITSUBA_TESTS:-0}" != 1 ]; then
  ci/mitsuba/ship_references.sh --check "$RADIORAY_MITSUBA_KEY_LOG" || status=1
fi

after=$(tree_state)
if [ "$before" != "$after" ]; then
  echo "ci/test.sh: the test run changed the repository (tracked or new files; a golden rewritten or a file written beside a scene):" >&2
  diff <(echo "$before") <(echo "$after") >&2 || true
  status=1
fi
if [ -s "$skipped_log" ]; then
  for v in $skip_switches; do
    n=$(grep -c "^$v " "$skipped_log" || true)
    [ "$n" = 0 ] || echo "ci/test.sh: SKIPPED $n tests ($v=1)"
  done
  echo "ci/test.sh: SKIPPED $(wc -l < "$skipped_log") tests in all, listed in $skipped_log"
else
  set_switches=""
  for v in $skip_switches; do [ "${!v:-0}" = 1 ] && set_switches="$set_switches $v"; done
  echo "ci/test.sh: no test skipped${set_switches:+ (set but unused:$set_switches)}"
fi
[ "$status" = 0 ] || exit "$status"

# The render farm through a real single-node Slurm (installs slurm-wlm and munge if missing).
if [ $# -eq 0 ]; then
  ci/slurm/test.sh
else
  echo "ci/test.sh: arguments given (a filtered run): the Slurm test runs only with none"
fi
