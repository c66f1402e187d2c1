#!/usr/bin/env bash
# Debian/Ubuntu libraries the Python wheels expect but do not ship:
#   Open3D: libusb-1.0-0, libgomp1; VTK offscreen: libgl1, libegl1, libegl-mesa0, libosmesa6;
#   Qt under Xvfb: xvfb, xauth, libxkbcommon-x11-0 and the libxcb-* family, libdbus-1-3, libfontconfig1;
#   Mitsuba's LLVM variant: libllvm19 (optional; without it the scalar variant is used);
#   the Makefile's `python3 -m venv`: python3 and python3-venv (a stock Debian/Ubuntu lacks the latter).
# Installs only what is missing, quietly (apt's errors still show); needs root (or sudo) the first time, then is
# a no-op. With --check it installs nothing: it lists what is missing and exits 1, or exits 0 when nothing is.
set -euo pipefail

required=(python3 python3-venv libusb-1.0-0 libgomp1 libgl1 libegl1 libegl-mesa0 libosmesa6 xvfb xauth libxkbcommon-x11-0
  libxcb-cursor0 libxcb-icccm4 libxcb-keysyms1 libxcb-image0 libxcb-render-util0 libxcb-xinerama0
  libxcb-shape0 libxcb-randr0 libxcb-xkb1 libdbus-1-3 libfontconfig1)
optional=(libllvm19)

if ! command -v dpkg-query >/dev/null 2>&1 || ! command -v apt-get >/dev/null 2>&1; then
  echo "install-system-deps: not a Debian-like system; install the equivalents of: ${required[*]}" >&2
  exit 0
fi

missing=()
for pkg in "${required[@]}" "${optional[@]}"; do
  dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q "install ok installed" || missing+=("$pkg")
done
[ ${#missing[@]} -eq 0 ] && exit 0
if [ "${1:-}" = "--check" ]; then
  echo "install-system-deps: missing: ${missing[*]}"
  exit 1
fi

if [ "$(id -u)" -eq 0 ]; then sudo=""; elif command -v sudo >/dev/null 2>&1; then sudo="sudo"; else
  echo "install-system-deps: please install (as root): apt-get install ${missing[*]}" >&2
  exit 1
fi
export DEBIAN_FRONTEND=noninteractive
$sudo apt-get update -qq >/dev/null
available=()
for pkg in "${missing[@]}"; do
  if apt-cache show "$pkg" >/dev/null 2>&1; then available+=("$pkg"); else
    case " ${optional[*]} " in *" $pkg "*) echo "install-system-deps: optional $pkg is not available; skipping" >&2 ;;
      *) echo "install-system-deps: required $pkg is not available from apt" >&2; exit 1 ;; esac
  fi
done
[ ${#available[@]} -eq 0 ] || $sudo apt-get install -y -qq --no-install-recommends "${available[@]}" >/dev/null
