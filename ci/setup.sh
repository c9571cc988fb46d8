#!/usr/bin/env bash
# One-step set-up on a fresh Debian/Ubuntu machine: Mesa's software Vulkan (lavapipe), then
# wgpu-shade with its test extras in ./.venv.  Safe to run again; uses sudo when not root.
set -euo pipefail
cd "$(dirname "$0")/.."
SUDO=""
[ "$(id -u)" -eq 0 ] || SUDO="sudo"
need=()
# lavapipe renders; libosmesa6 (Mesa's fixed-function OpenGL) is what the tests check the gl
# profile against; chromium (headless) opens the example gallery in tests/test_gallery.py
for pkg in mesa-vulkan-drivers libosmesa6 chromium; do
    dpkg -s "$pkg" >/dev/null 2>&1 || need+=("$pkg")
done
python3 -c "import ensurepip, venv" >/dev/null 2>&1 || need+=(python3-venv)
if [ ${#need[@]} -gt 0 ]; then
    echo "installing ${need[*]} with apt" >&2
    $SUDO apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "${need[@]}" >/dev/null
fi
[ -x .venv/bin/python ] || python3 -m venv .venv
.venv/bin/python -m pip install -q --upgrade pip >/dev/null
.venv/bin/python -m pip install -q -e ".[test]"
# pyrender, for tests/test_offscreen.py's one-line switch: its PyOpenGL==3.1.0 pin conflicts with
# the gl profile's OSMesa tests (>= 3.1.5, in the test extra), so it goes in without its pins
.venv/bin/python -m pip install -q --no-deps "pyrender==0.1.45" "pyglet<2" freetype-py imageio \
    networkx
echo "set-up done: .venv/bin/wgpu-shade and .venv/bin/python -m pytest are ready" >&2
