#!/usr/bin/env bash
# The main job, end to end: installs what is needed, builds the twin and
# runs the demo scene (eight robots crossing a circle under the barrier
# certificates). Output goes to recordings/demo/: summary.json, the MCAP
# log run.mcap, the rerun recording run.rrd and the video run.mp4.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/deps.sh
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-$(mktemp -d)}"
chmod 700 "$XDG_RUNTIME_DIR" 2>/dev/null || true
cargo build --release -p twin
# Where cargo put it (CARGO_TARGET_DIR, if the caller set one).
exec "${CARGO_TARGET_DIR:-target}/release/twin" run scenes/demo.toml --out recordings/demo \
    --rrd recordings/demo/run.rrd --video recordings/demo/run.mp4 "$@"
