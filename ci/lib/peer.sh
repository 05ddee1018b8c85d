# Sourced by the scripts that judge radioray against Mitsuba (ci/accuracy.sh,
# ci/adaptive_vs_mitsuba.sh), from the repository root.

# Mitsuba's Python, the release radioray and the compare example: sets $python, $bin, $compare.
peer_setup() {
  ci/mitsuba_setup.sh >/dev/null
  python=${RADIORAY_MITSUBA_PYTHON:-target/mitsuba-venv/bin/python}
  cargo build --release --locked --quiet --bin radioray --example compare
  bin=target/release/radioray
  compare=target/release/examples/compare
}

# export_scene SCENE WIDTH DIR: `builtin` or a scene file, exported to DIR/NAME.mitsuba at
# WIDTH pixels wide and the height of its camera's aspect. Sets $name (cornell for the
# built-in box), $arg (the scene argument radioray takes: none for the box) and $h.
export_scene() {
  local scene=$1 width=$2 dir=$3 cw ch
  name=$(basename "$scene" .toml)
  arg=()
  [ "$scene" != builtin ] && arg=("$scene") || name=cornell
  # The camera's size from a first export, then the export at the chosen width.
  read -r cw ch < <("$bin" export-mitsuba "${arg[@]}" -o "$dir/$name.mitsuba" | sed -E 's/.*\(([0-9]+)x([0-9]+),.*/\1 \2/')
  h=$(( (width * ch + cw / 2) / cw ))
  "$bin" export-mitsuba "${arg[@]}" -o "$dir/$name.mitsuba" --width "$width" --height "$h" >/dev/null
}
