#!/usr/bin/env bash
# Installs, idempotently, what radioray needs at run time on Debian: the Vulkan loader,
# Mesa's software Vulkan driver (lavapipe), the Khronos validation layers, and for
# `radioray view` the X11 client libraries, Xvfb and xdotool (its tests start their own server and type keys).
#
# On Debian 12 (bookworm) lavapipe comes from Debian's own bookworm-backports suite
# (Mesa 25), signed by the archive keyring every Debian machine has. Mesa 22.3, bookworm's
# own, runs the same binary 2-2.8x slower with bit-identical images and has no
# VK_KHR_ray_query, so the `--accel rayquery` path could not be tested without a GPU.
# Only the Mesa and libdrm packages are pinned to the backports suite; nothing else on the
# machine moves. RADIORAY_SYSTEM_MESA=1 keeps whatever Mesa the system has (the code works
# on Mesa 22.3 too: without ray queries the compute traversal is used).
#
# The Rust toolchain is not installed here: cargo brings everything else.
set -euo pipefail

packages=(libvulkan1 mesa-vulkan-drivers vulkan-validationlayers)
# `radioray view` (winit's X11 backend loads these at run time) and its tests' X server.
packages+=(xvfb libx11-6 libx11-xcb1 libxcursor1 libxi6 libxrandr2 libxkbcommon-x11-0)
# xdotool types keys into the viewer's window under Xvfb (XTEST) in tests/view.rs.
packages+=(xdotool)
# The Mesa (and libdrm, which Mesa 25 needs at its newer version) packages taken from
# bookworm-backports; every other package keeps its bookworm version.
pinned="mesa-vulkan-drivers mesa-libgallium libegl-mesa0 libgbm1 libgl1-mesa-dri libglx-mesa0 libgl1-mesa-dev libglapi-mesa libdrm-common libdrm2 libdrm-amdgpu1 libdrm-intel1 libdrm-nouveau2 libdrm-radeon1"
sources_file=/etc/apt/sources.list.d/radioray-bookworm-backports.sources
pin_file=/etc/apt/preferences.d/radioray-mesa-backports

# Prints the installed version of a package, or nothing (never fails: under pipefail a
# missing package would otherwise end the script before it installs anything).
installed_version() {
  { dpkg-query -W -f='${Status} ${Version}' "$1" 2>/dev/null || true; } | sed -n 's/^install ok installed //p'
}

codename=""
[ -r /etc/os-release ] && codename=$(. /etc/os-release && echo "${VERSION_CODENAME:-}")
use_backports=0
if [ "$codename" = bookworm ] && [ "${RADIORAY_SYSTEM_MESA:-0}" != 1 ]; then
  use_backports=1
fi

missing=()
for p in "${packages[@]}"; do
  [ -n "$(installed_version "$p")" ] || missing+=("$p")
done
mesa=$(installed_version mesa-vulkan-drivers)
old_mesa=0
if [ "$use_backports" = 1 ] && [ -n "$mesa" ] && dpkg --compare-versions "$mesa" lt 25; then
  old_mesa=1
fi

if [ ${#missing[@]} -eq 0 ] && [ "$old_mesa" = 0 ]; then
  echo "ci/setup.sh: Vulkan loader, lavapipe (Mesa $mesa) and validation layers already installed"
  exit 0
fi

sudo=""
if [ "$(id -u)" -ne 0 ]; then
  command -v sudo >/dev/null || { echo "ci/setup.sh: run as root or install sudo to install: ${missing[*]} (Mesa from bookworm-backports)" >&2; exit 1; }
  sudo="sudo"
fi
export DEBIAN_FRONTEND=noninteractive

if [ "$use_backports" = 1 ]; then
  if ! grep -rqs "bookworm-backports" /etc/apt/sources.list /etc/apt/sources.list.d/; then
    echo "ci/setup.sh: adding Debian's bookworm-backports suite ($sources_file)"
    printf '%s\n' "Types: deb" "URIs: http://deb.debian.org/debian" "Suites: bookworm-backports" \
      "Components: main" "Signed-By: /usr/share/keyrings/debian-archive-keyring.gpg" | $sudo tee "$sources_file" >/dev/null
  fi
  if [ ! -f "$pin_file" ]; then
    echo "ci/setup.sh: pinning only the Mesa and libdrm packages to bookworm-backports ($pin_file)"
    printf '%s\n' "# radioray (ci/setup.sh): lavapipe from Mesa 25; nothing else from backports." \
      "Package: $pinned" "Pin: release n=bookworm-backports" "Pin-Priority: 990" | $sudo tee "$pin_file" >/dev/null
  fi
fi

what="${missing[*]:-}"
[ "$old_mesa" = 1 ] && what="$what Mesa 25 from bookworm-backports (replacing Mesa $mesa)"
echo "ci/setup.sh: installing$([ -n "${missing[*]:-}" ] && echo " ") $what" | tr -s ' '

$sudo apt-get update -qq
if [ "$use_backports" = 1 ]; then
  # Installed Mesa packages are upgraded together, so no two Mesa versions are mixed.
  upgrade=()
  for p in $pinned; do
    [ -n "$(installed_version "$p")" ] && upgrade+=("$p")
  done
  $sudo apt-get install -y -qq --no-install-recommends "${packages[@]}" "${upgrade[@]}" >/dev/null
else
  $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi
echo "ci/setup.sh: done (lavapipe from Mesa $(installed_version mesa-vulkan-drivers))"
