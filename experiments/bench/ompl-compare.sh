#!/usr/bin/env bash
# Native OMPL's RRTConnect on the same obstacles as Tandem's planner, so that the figure
# "Tandem planning is N x faster than OMPL" can be reproduced.
#
#   experiments/bench/ompl-compare.sh [-r REPEATS]      (from anywhere in the checkout)
#
# For each case (scene, object) below: the Rust example `obstacle_boxes` builds the scene's
# model as the planning bench does and prints the workspace, every obstacle part's world AABB
# at session time 0 and the object's start, goal and bounds (JSON); the C++ program
# experiments/bench/ompl/rrtconnect.cpp (Debian's libompl-dev, OMPL 1.5.2) then plans the
# object as a translating axis-aligned box in R^3 (no rotation), with an exact box-overlap
# validity test (touching is not a collision), OMPL's DiscreteMotionValidator at about 1 cm
# resolution and og::RRTConnect with its default range, for seeds 1..30 with a 10 s limit
# each. It prints per seed the solve time (ss.getLastPlanComputationTime(); the setup, ss.setup(),
# is printed apart), and the median and mean over the exact solutions. The OMPL program is
# run REPEATS times (default 3) per case, since a shared machine's timings are noisy.
#
# Tandem's own figure is `cargo bench -p tandem-planner --bench planning`, column "cold p50":
# SemanticPlanner::new + plan per query, as `tandem plan --json` times its planning_time_ms
# (p50 over 200 seeds). Divide OMPL's median solve time by it. The problems are not the
# same: Tandem plans the object in SE(3) (it may rotate) through its topological and semantic
# layers; OMPL here only translates it, which is the easier problem for a sampling planner.
# Moving obstacles are frozen at time 0 in both. Both figures are single-threaded; compare
# them on the same machine (the core count is printed).
set -euo pipefail
repeats=3
if [[ ${1:-} == -r ]]; then repeats=$2; shift 2; fi
if [[ $# -ne 0 ]]; then sed -n '2,25p' "$0" >&2; exit 2; fi
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
cd "$root"
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-/var/tmp/tandem-target}"
export CARGO_INCREMENTAL=0

if ! dpkg -s libompl-dev > /dev/null 2>&1; then
    sudo=""
    if [[ $(id -u) -ne 0 ]]; then sudo=sudo; fi
    $sudo apt-get install -y libompl-dev
fi

work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
src=experiments/bench/ompl/rrtconnect.cpp
bin="$work/rrtconnect"
# Debian's ompl.pc asks for -std=c++14 (dropped: the program is C++17) and lists boost's
# unversioned .so files, which libompl-dev does not install: then the fallback links -lompl
# alone (libompl.so carries its boost dependencies).
if pc=$(pkg-config --cflags --libs ompl 2> /dev/null); then
    pc=$(tr ' ' '\n' <<< "$pc" | grep -v -e '^-std=' -e 'NOTFOUND' | tr '\n' ' ')
    # shellcheck disable=SC2086
    g++ -O2 -std=c++17 -o "$bin" "$src" $pc 2> "$work/g++.log" || rm -f "$bin"
fi
if [[ ! -x $bin ]]; then
    echo "(pkg-config ompl unusable for linking; using -I/usr/include/ompl-1.5 -lompl)"
    g++ -O2 -std=c++17 -o "$bin" "$src" -I/usr/include/ompl-1.5 -I/usr/include/eigen3 -lompl
fi

cargo build --release --locked -q -p tandem-planner --example obstacle_boxes
echo "cores: $(nproc); OMPL program run $repeats times per case"
for case in "experiments/scenes/env1.toml cube" \
    "crates/tandem-model/tests/scenes/four_rooms.toml cube"; do
    read -r scene object <<< "$case"
    echo
    echo "=== $scene $object"
    cargo run --release --locked -q -p tandem-planner --example obstacle_boxes -- \
        "$scene" "$object" > "$work/boxes.json"
    for r in $(seq "$repeats"); do
        "$bin" "$work/boxes.json" > "$work/run.$r"
        if [[ $r -eq 1 ]]; then cat "$work/run.$r"; else tail -n 2 "$work/run.$r"; fi
    done
    echo "--- $scene $object, nproc $(nproc): median solve ms per run:" \
        "$(sed -n 's/^solve ms: median \([0-9.na]*\).*/\1/p' "$work"/run.* | paste -sd ' ')"
done
