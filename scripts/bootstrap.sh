#!/usr/bin/env bash
# Set up pixeldrive on a fresh Debian/Ubuntu machine: system packages, a venv in .venv, the
# CPU build of torch, and the package with its dev extras. Safe to run again: it only adds
# what is missing. TORCS (for the real-game tests) is opt-in:
#   PIXELDRIVE_TORCS=1 bash scripts/bootstrap.sh     or     bash scripts/bootstrap.sh --with-torcs
set -euo pipefail
cd "$(dirname "$0")/.."

PYTHON=${PYTHON:-python3}
TORCH_VERSION=${TORCH_VERSION:-2.13.0}
TORCHVISION_VERSION=${TORCHVISION_VERSION:-0.28.0}  # the torchvision built for TORCH_VERSION
APT_PACKAGES="xvfb xdotool x11-utils"
for arg in "$@"; do
  case "$arg" in
    --with-torcs) PIXELDRIVE_TORCS=1 ;;
    *) echo "bootstrap: unknown option $arg (known: --with-torcs)" >&2; exit 2 ;;
  esac
done

missing=""
for cmd in Xvfb xdotool xwininfo; do
  command -v "$cmd" >/dev/null 2>&1 || missing="yes"
done
if [ "${PIXELDRIVE_TORCS:-0}" = "1" ]; then
  APT_PACKAGES="$APT_PACKAGES torcs"
  [ -x /usr/lib/x86_64-linux-gnu/torcs/torcs-bin ] || missing="yes"
fi
if [ -n "$missing" ]; then
  if [ "$(id -u)" = "0" ]; then SUDO=""; elif command -v sudo >/dev/null 2>&1; then SUDO="sudo"; else SUDO="none"; fi
  if [ "$SUDO" = "none" ]; then
    echo "bootstrap: cannot install $APT_PACKAGES (not root, no sudo); the screen tests need Xvfb" >&2
  else
    echo "bootstrap: installing $APT_PACKAGES"
    export DEBIAN_FRONTEND=noninteractive
    $SUDO apt-get update -qq
    $SUDO apt-get install -y -qq $APT_PACKAGES >/dev/null
  fi
fi

if [ ! -x .venv/bin/python ]; then
  echo "bootstrap: creating .venv"
  "$PYTHON" -m venv .venv
fi
# pip can be configured with local find-links folders that do not exist on every machine;
# its warnings about them are noise here
pip_install() {
  .venv/bin/python -m pip install -q "$@" 2>&1 | { grep -v "^WARNING: Location 'file://" || true; }
}
pip_install --upgrade pip
# torch is pinned here, not in pyproject.toml: the CPU wheel of this version
if ! .venv/bin/python -c "import torch, sys; sys.exit(torch.__version__.split('+')[0] != '$TORCH_VERSION')" 2>/dev/null; then
  echo "bootstrap: installing torch==$TORCH_VERSION"
  pip_install "torch==$TORCH_VERSION"
fi
echo "bootstrap: installing pixeldrive[dev]"
# the dev extra has gymnasium[box2d]: Box2D ships wheels, and where pip must build it from
# source it needs swig (from pip) and a C++ compiler
if ! .venv/bin/python -c "import Box2D" 2>/dev/null && ! command -v swig >/dev/null 2>&1; then
  pip_install swig
fi
export PATH="$PWD/.venv/bin:$PATH"  # where pip's swig lands, for the Box2D build
pip_install -e ".[dev]"
# LeRobot (dataset export --format lerobot and its test) pins an older torch and torchvision:
# it goes in without its requirements (the dev extra holds those its dataset code imports),
# and torchvision is pinned beside torch, so pip stops rather than change torch
LEROBOT_VERSION=$(.venv/bin/python -c "from pixeldrive.data.lerobot_export import LEROBOT_VERSION as v; print(v)")
echo "bootstrap: installing torchvision==$TORCHVISION_VERSION and lerobot==$LEROBOT_VERSION (--no-deps)"
pip_install "torchvision==$TORCHVISION_VERSION" "torch==$TORCH_VERSION"
pip_install --no-deps "lerobot==$LEROBOT_VERSION"
if ! .venv/bin/python -c "import torch, sys; sys.exit(torch.__version__.split('+')[0] != '$TORCH_VERSION')"; then
  echo "bootstrap: torch is no longer $TORCH_VERSION after the installs above" >&2
  exit 1
fi
echo "bootstrap: done (.venv/bin/pixeldrive --help)"
