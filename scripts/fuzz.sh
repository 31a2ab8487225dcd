#!/usr/bin/env bash
# Fuzzes every target of fuzz/ for SECONDS each (default 600), two at a time (one per
# core), from its seeds (fuzz/seeds/<target>/) and what earlier runs found
# (fuzz/corpus/<target>/, where new inputs go), then minimizes each corpus (cargo fuzz
# cmin) so that what is committed stays small. Needs the nightly toolchain and
# `cargo install cargo-fuzz`.
# A crash, a hang (-timeout) or an allocation beyond -malloc_limit_mb stops a target and
# leaves the input in fuzz/artifacts/<target>/ (once fixed, keep it in
# fuzz/found/<target>/, which tests/fuzz_corpora.rs replays); the log is in
# fuzz/logs/<target>.log.
#   scripts/fuzz.sh [SECONDS] [TARGET...]
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-600}
shift || true
targets=("$@")
if [ ${#targets[@]} -eq 0 ]; then
    mapfile -t targets < <(cargo +nightly fuzz list)
fi
mkdir -p fuzz/logs
cargo +nightly fuzz build --release >/dev/null
run() {
    local t=$1
    mkdir -p "fuzz/corpus/$t"
    cargo +nightly fuzz run --release "$t" "fuzz/corpus/$t" "fuzz/seeds/$t" -- \
        -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -malloc_limit_mb=512 \
        -max_len=65536 -print_final_stats=1 >"fuzz/logs/$t.log" 2>&1
    echo "$t: $(grep -E '^stat::number_of_executed_units' "fuzz/logs/$t.log" | awk '{print $2}') runs, ok"
}
status=0
for ((i = 0; i < ${#targets[@]}; i += 2)); do
    pids=()
    for t in "${targets[@]:i:2}"; do
        run "$t" & pids+=($!)
    done
    for p in "${pids[@]}"; do wait "$p" || status=1; done
done
for t in "${targets[@]}"; do
    cargo +nightly fuzz cmin --release "$t" "fuzz/corpus/$t" >"fuzz/logs/$t.cmin.log" 2>&1 || status=1
done
exit $status
