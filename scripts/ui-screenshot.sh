#!/usr/bin/env bash
# Regenerates docs/ui.png, the README's picture of the debug window: the default
# simulation (the pilot teaches `indoor`, then the repeat) under Xvfb, the window closing
# by itself 75 s in — during the first leg of the repeat — with a screenshot just before.
# Needs xvfb-run and Mesa's GL (Debian: xvfb libgl1-mesa-dri libegl1), as .ci/run installs.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --features ui
xvfb-run -a -s "-screen 0 1600x1000x24" \
    target/release/groundtrack sim --ui --ui-seconds "${1:-75}" --ui-screenshot docs/ui.png
echo "docs/ui.png"
