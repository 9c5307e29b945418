#!/usr/bin/env bash
# Regenerates the pictures of docs/ from fresh simulated trials:
#   docs/screenshot.png          the demo trial (environment 1, Fig. 11 a)
#   docs/screenshot-shapes.png   the shapes scene (Fig. 15 a: the triangle through the pentagonal hole)
#   docs/screenshot-compare.png  three trials of environment 1 compared (two scripts, three seeds)
# Needs a built `tandem` (TANDEM=path, default: cargo run --locked), then scripts/screenshot.sh
# (which installs chromium, playwright-core and the Rerun viewer when missing).
set -euo pipefail
cd "$(dirname "$0")/.."
out="${OUT:-target/docs-screenshots}"
mkdir -p "$out/cmp"
if [ -n "${TANDEM:-}" ]; then T=("$TANDEM"); else cargo build --locked --quiet; T=(cargo run --locked --quiet --); fi
"${T[@]}" demo --out "$out/demo" >/dev/null
"${T[@]}" run --quiet --scene experiments/scenes/shapes.toml --object triangle \
    --script experiments/scripts/shapes-fig15a-pentagonal-hole.toml --seed 13 --duration 8 --record "$out/shapes.mcap"
"${T[@]}" view "$out/shapes.mcap" --save "$out/shapes.rrd" >/dev/null
"${T[@]}" run --quiet --scene experiments/scenes/env1.toml --object cube \
    --script experiments/scripts/env1-fig11a-narrow-passage.toml --seed 7 --duration 10 --record "$out/cmp/fig11a-seed7.mcap"
"${T[@]}" run --quiet --scene experiments/scenes/env1.toml --object cube \
    --script experiments/scripts/env1-fig11b-third-step.toml --seed 7 --duration 10 --record "$out/cmp/fig11b-seed7.mcap"
"${T[@]}" run --quiet --scene experiments/scenes/env1.toml --object cube --seed 8 --duration 10 --record "$out/cmp/compliant-seed8.mcap"
"${T[@]}" view "$out/cmp" --save "$out/compare.rrd" >/dev/null
scripts/screenshot.sh "$out/demo/demo.rrd" docs/screenshot.png
scripts/screenshot.sh "$out/shapes.rrd" docs/screenshot-shapes.png
scripts/screenshot.sh "$out/compare.rrd" docs/screenshot-compare.png
echo "wrote docs/screenshot.png docs/screenshot-shapes.png docs/screenshot-compare.png"
