#!/usr/bin/env bash
# Runs every fuzz target (TARGETS="a b" for some) for N executions (default 10^7), each seeded with the project's own
# files of its format; fails on the first crash, timeout (> 5 s) or allocation over 1 GB.
# Prints the executions and the coverage reached per target.
set -euo pipefail
cd "$(dirname "$0")/.."
RUNS="${1:-10000000}"
TARGETS="${TARGETS:-scene_parse mesh_scene operator_script config_override study_file session_reader recover udp_packets tick_block}"
seed() {
    local t=$1 dir=fuzz/corpus/$1
    mkdir -p "$dir"
    case $t in
        scene_parse) cp experiments/scenes/*.toml crates/tandem-model/tests/bad_scenes/*.toml "$dir/" ;;
        mesh_scene) for m in experiments/scenes/meshes/* crates/tandem-model/tests/bad_scenes/*.obj; do
                        { printf '\000\000\000\000\000\000\000\360\077'; cat "$m"; } > "$dir/$(basename "$m")"; done ;;
        operator_script) cp experiments/scripts/*.toml "$dir/" ;;
        config_override) printf '[trajectory]\nsession_capacity = 1000\n' > "$dir/capacity.toml"
                         printf 'rate_hz = 500.0\n' > "$dir/rate.toml" ;;
        study_file) cp experiments/studies/*.toml "$dir/" ;;
        session_reader|recover) cp recordings/golden/*.mcap "$dir/" 2>/dev/null || true ;;
        tick_block) cp fuzz/seeds/tick_block/* "$dir/" ;;
        udp_packets) printf '\014\001\000\000\000\000\000\000\000\000\000\000\000' > "$dir/one.bin" ;;
    esac
}
# What cargo-fuzz does (without a sanitizer: the code is safe Rust), so that only the nightly
# toolchain is needed; `--target` keeps the flags off build scripts and proc macros.
HOST="$(rustc -vV | sed -n 's/^host: //p')"
export RUSTFLAGS="-Cpasses=sancov-module -Cllvm-args=-sanitizer-coverage-level=4 \
 -Cllvm-args=-sanitizer-coverage-inline-8bit-counters -Cllvm-args=-sanitizer-coverage-pc-table \
 -Cllvm-args=-sanitizer-coverage-trace-compares --cfg fuzzing -Cdebug-assertions -Coverflow-checks"
export CARGO_TARGET_DIR="${FUZZ_TARGET_DIR:-$PWD/fuzz/target}"
# The file targets write their input to a temporary file every execution: in memory when the
# machine has /dev/shm (2.3x the executions per second of recover on this machine's disk).
if [ -z "${TMPDIR:-}" ] && [ -d /dev/shm ] && [ -w /dev/shm ]; then export TMPDIR=/dev/shm; fi
cargo +nightly build --manifest-path fuzz/Cargo.toml --release --target "$HOST" --bins
for t in $TARGETS; do
    seed "$t"
    mkdir -p "fuzz/artifacts/$t"
    # The file formats' targets run at 16 kB: a golden recording's first chunks, and ~4x the
    # executions per second of 64 kB inputs (which spend their time in zstd).
    case $t in session_reader|recover) max_len=16384 ;; *) max_len=65536 ;; esac
    echo "== $t: $RUNS runs, inputs up to $max_len bytes"
    rc=0
    "$CARGO_TARGET_DIR/$HOST/release/$t" "fuzz/corpus/$t" -runs="$RUNS" -timeout=5 \
        -rss_limit_mb=1024 -max_len="$max_len" -print_final_stats=1 \
        -artifact_prefix="fuzz/artifacts/$t/" > "fuzz/artifacts/$t.log" 2>&1 || rc=$?
    grep -E "^stat::number_of_executed_units|^stat::peak_rss_mb|^#[0-9]+ *DONE" "fuzz/artifacts/$t.log" || true
    if [ "$rc" != 0 ] || ls fuzz/artifacts/"$t"/* >/dev/null 2>&1; then
        tail -30 "fuzz/artifacts/$t.log" >&2
        echo "$t: crash, timeout or out-of-memory (exit $rc), input in fuzz/artifacts/$t/" >&2
        exit 1
    fi
done
