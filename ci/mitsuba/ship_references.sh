#!/usr/bin/env bash
# The Mitsuba references the tests read, shipped with the repository in
# ci/mitsuba/references/ so a clean clone's CI does not render them again (about 4 of its
# minutes on two cores). The tests ask render_reference.py with --shipped; each key asked
# is logged to $RADIORAY_MITSUBA_KEY_LOG (ci/test.sh: target/tmp/mitsuba-keys.txt).
#
#   ci/mitsuba/ship_references.sh --check KEYLOG   every shipped reference was asked for
#                                                  (exit 1 naming the stale ones), and
#                                                  which asked-for ones were rendered here
#   ci/mitsuba/ship_references.sh --ship KEYLOG    make the folder hold exactly the asked-for
#                                                  references, copied from the tests'
#                                                  cache (target/peer-test/cache)
#
# A shipped reference is Mitsuba's output for its key (a hash of the exported scene, every
# file it names, size, spp, seed, Mitsuba's version and variant, render_reference.py): a
# changed scene or exporter changes the key, and the test renders it live.
set -euo pipefail
cd "$(dirname "$0")/../.."
shipped=ci/mitsuba/references
cache=target/peer-test/cache
mode=${1:-}
log=${2:-}
if [ -z "$mode" ] || [ -z "$log" ] || [ ! -f "$log" ]; then
  echo "usage: ci/mitsuba/ship_references.sh --check|--ship KEYLOG (a log of the tests' keys: run ci/test.sh)" >&2
  exit 1
fi
asked=$(sort -u "$log")
have=$( (ls "$shipped" 2>/dev/null || true) | sed -n 's/^\([0-9a-f]\{16\}\)\.exr$/\1/p' | sort -u)
case $mode in
  --check)
    stale=$(comm -13 <(echo "$asked") <(echo "$have") | sed '/^$/d')
    live=$(comm -23 <(echo "$asked") <(echo "$have") | sed '/^$/d')
    if [ -n "$live" ]; then
      echo "ship_references: $(echo "$live" | wc -l) references were rendered live, not shipped (ci/mitsuba/ship_references.sh --ship $log saves CI that time)"
    fi
    if [ -n "$stale" ]; then
      echo "ship_references: shipped references no test asks for any more (ci/mitsuba/ship_references.sh --ship $log removes them):" >&2
      echo "$stale" | sed 's/^/  /' >&2
      exit 1
    fi
    echo "ship_references: all $(echo "$have" | sed '/^$/d' | wc -l) shipped references were read"
    ;;
  --ship)
    mkdir -p "$shipped"
    for key in $(comm -13 <(echo "$asked") <(echo "$have")); do
      rm -f "$shipped/$key".exr "$shipped/$key".json "$shipped/$key".diffuse.exr
    done
    for key in $asked; do
      [ -f "$shipped/$key.exr" ] && continue
      if [ ! -f "$cache/$key.exr" ]; then
        echo "ship_references: $key is not in $cache (was it shipped already, or the run cut short?)" >&2
        exit 1
      fi
      cp "$cache/$key".exr "$cache/$key".json "$shipped/"
      [ -f "$cache/$key.diffuse.exr" ] && cp "$cache/$key.diffuse.exr" "$shipped/"
      # The JSON names this machine's paths: keep only what is the reference's.
      python3 - "$shipped/$key.json" <<'PY'
import json, sys
path = sys.argv[1]
info = json.load(open(path))
for k in ("exr", "json", "mask", "scene_dir"):
    info.pop(k, None)
json.dump(info, open(path, "w"), indent=1)
PY
    done
    echo "ship_references: $shipped holds $(ls "$shipped" | grep -c '^[0-9a-f]*\.exr$' || true) references, $(du -sh "$shipped" | cut -f1)"
    ;;
  *)
    echo "ship_references: unknown mode $mode (--check or --ship)" >&2
    exit 1
    ;;
esac
