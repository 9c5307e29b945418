#!/usr/bin/env bash
# Whole-process replay speed, as a user meets it (issue 17): `tandem replay REC` of a slow,
# compliant operator's trial in environment 1 (about 105 s of session at 1 kHz), start-up,
# scene build and report included. Runs of the binaries given alternate, so that a VM's drift
# in speed affects them alike.
#
#   experiments/bench/replay-speed.sh [-n RUNS] BIN [BIN ...]
#
# BIN: a `tandem` binary (e.g. target/release/tandem, or a copy of an older build). The
# recording is made once, by the first BIN, in a temporary directory. Prints, per binary,
# the median and best wall time, the multiple of real time, and the median CPU time (user +
# system: above the wall time when reading and replaying overlap), with the core count.
set -euo pipefail
runs=15
if [[ ${1:-} == -n ]]; then runs=$2; shift 2; fi
if [[ $# -eq 0 ]]; then sed -n '2,12p' "$0" >&2; exit 2; fi
dir="$(mktemp -d)"
trap 'rm -rf "$dir"' EXIT
cat > "$dir/slow.toml" <<'EOF'
[operator]
compliance = 1.0
reaction_delay = 0.05
speed = 0.05
noise = 0.01
EOF
"$1" run --script "$dir/slow.toml" --record "$dir/slow.mcap" --duration 120 > "$dir/run.log" 2>&1
session_s=$(sed -n 's/^recorded [0-9]* ticks (\([0-9.]*\) s of session time).*/\1/p' "$dir/run.log")
echo "$(grep "^recorded" "$dir/run.log")"
echo "cores: $(nproc); $runs runs of each binary, alternating"
TIMEFORMAT='%R %U %S'
for i in $(seq "$runs"); do
    for k in $(seq $#); do
        bin=${!k}
        { time "$bin" replay "$dir/slow.mcap" > "$dir/out.$k" 2>&1; } 2>> "$dir/t.$k"
        grep -q '\*\*Bit-identical\*\*' "$dir/out.$k" || { cat "$dir/out.$k" >&2; exit 1; }
    done
done
for k in $(seq $#); do
    cpu=$(awk '{ print $2 + $3 }' "$dir/t.$k" | sort -n | awk '{ v[NR] = $1 } END { print v[int((NR + 1) / 2)] }')
    sort -n "$dir/t.$k" | awk -v bin="${!k}" -v s="$session_s" -v cpu="$cpu" '
        { wall[NR] = $1 }
        END {
            m = wall[int((NR + 1) / 2)]
            printf "%s: wall median %.3f s (%.0fx real time), best %.3f s (%.0fx); CPU median %.3f s\n",
                bin, m, s / m, wall[1], s / wall[1], cpu
        }'
done
