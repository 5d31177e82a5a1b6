#!/usr/bin/env bash
# Installs the system packages and Python tools the twin needs, idempotently.
# Called by scripts/demo.sh and scripts/test.sh; safe to run again.
set -euo pipefail

APT_PACKAGES=(
    pkg-config clang libclang-dev          # opencv's binding generator
    libopencv-dev libopencv-contrib-dev    # ArUco tracking (OpenCV 4.6, contrib aruco)
    mesa-vulkan-drivers                    # lavapipe: software Vulkan for the offscreen renderer
    ffmpeg                                 # video encoding and ffprobe
    slurmctld slurmd slurm-client munge    # twin verify --slurm: the real single-node Slurm test
    chromium chromium-driver               # twin serve's browser test (headless, WebDriver)
)
# Independent readers used by the tests: the MCAP Python reader and rerun's own CLI,
# at the same version as the rerun crate.
PIP_PACKAGES=(mcap==1.6.0 rerun-sdk==0.36.3 protobuf==7.37.0)
# The testbed's library set, which experiment scripts run against
# (twin/python/requirements.txt: numpy, matplotlib, scipy, cvxopt, pytest).
while read -r line; do
    line="${line%%#*}"; line="${line// /}"
    [ -n "$line" ] && PIP_PACKAGES+=("$line")
done < "$(dirname "$0")/../twin/python/requirements.txt"

missing=()
for p in "${APT_PACKAGES[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
    SUDO=""; [ "$(id -u)" -eq 0 ] || SUDO="sudo"
    echo "deps: installing ${missing[*]}" >&2
    $SUDO apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

# Python tools live in a venv inside the checkout's target dir (ignored by git).
VENV="${TWIN_VENV:-$(cd "$(dirname "$0")/.." && pwd)/target/pyenv}"
if [ ! -x "$VENV/bin/python" ]; then
    python3 -m venv "$VENV"
fi
need_pip=0
for p in "${PIP_PACKAGES[@]}"; do
    name="${p%%==*}"; want="${p##*==}"
    have=$("$VENV/bin/python" -m pip show "$name" 2>/dev/null | sed -n "s/^Version: //p" || true)
    [ "$have" = "$want" ] || need_pip=1
done
if [ $need_pip -eq 1 ]; then
    echo "deps: installing ${PIP_PACKAGES[*]} into $VENV" >&2
    "$VENV/bin/python" -m pip install -q --disable-pip-version-check "${PIP_PACKAGES[@]}"
fi

# A bare-metal target, so CI proves the firmware crate really is no_std.
if command -v rustup >/dev/null 2>&1; then
    rustup target list --installed 2>/dev/null | grep -q '^thumbv7em-none-eabihf$' \
        || rustup target add thumbv7em-none-eabihf >/dev/null 2>&1 \
        || echo "deps: could not add thumbv7em-none-eabihf (offline?)" >&2
fi
