#!/usr/bin/env bash
# Runs every test of the twin on this machine, installing what the tests
# need first (system packages, the independent MCAP and rerun readers).
# Usage: scripts/test.sh [extra cargo test args]
set -euo pipefail
cd "$(dirname "$0")/.."

scripts/deps.sh

export TWIN_VENV="${TWIN_VENV:-$PWD/target/pyenv}"
export TWIN_PYTHON="$TWIN_VENV/bin/python"
# Mesa wants a private runtime dir; without one it only complains.
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-$(mktemp -d)}"
chmod 700 "$XDG_RUNTIME_DIR" 2>/dev/null || true

# One profile for everything: rapier and clarabel are 15-30x slower in debug.
cargo test --release --workspace "$@"

# The rps package's own tests (pytest), against the twin binary just built
# (its barrier certificates are solved by the twin).
TARGET_DIR="${CARGO_TARGET_DIR:-$PWD/target}"
TWIN_BIN="$TARGET_DIR/release/twin" MPLBACKEND=Agg "$TWIN_PYTHON" -m pytest -q -p no:cacheprovider twin/python/tests

# The firmware really is no_std: build it for a bare-metal target.
if rustup target list --installed 2>/dev/null | grep -q '^thumbv7em-none-eabihf$'; then
    cargo build --release -p firmware --no-default-features --target thumbv7em-none-eabihf
    # The workspace build turns on firmware/std through the emulator: lint
    # the no_std configuration on its own.
    cargo clippy --release -p firmware --no-default-features --target thumbv7em-none-eabihf -- -D warnings
else
    echo "test.sh: thumbv7em-none-eabihf not installed; skipping the bare-metal firmware build" >&2
fi

# Benchmarks are run by hand (cargo bench); make sure they still build.
cargo build --release --workspace --benches

# The workspace is clippy-clean (tests and benches included): keep it so.
cargo clippy --release --workspace --all-targets -- -D warnings
echo "test.sh: all tests passed"
