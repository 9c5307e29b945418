#!/bin/sh
# The operator station's browser tests (docs/operator-station.md): Playwright (playwright-core)
# driving Debian's Chromium against the real `tandem` binary.
#   tests/browser/run.sh                 # all tests
#   tests/browser/run.sh xr.test.mjs     # some
# Env: TANDEM_BIN (default $CARGO_TARGET_DIR/debug/tandem, CARGO_TARGET_DIR default
# /var/tmp/tandem-target), CHROMIUM (default /usr/bin/chromium), TANDEM_KEEP_OUT=1 keeps
# the scratch folders (recordings) of the tests.
set -eu
cd "$(dirname "$0")"
CHROMIUM="${CHROMIUM:-/usr/bin/chromium}"
if [ ! -x "$CHROMIUM" ]; then
  echo "run.sh: no Chromium at $CHROMIUM (apt-get install chromium, or set CHROMIUM)" >&2
  exit 2
fi
export CHROMIUM
if [ ! -d node_modules ]; then
  npm ci --no-audit --no-fund
fi
if [ "$#" -eq 0 ]; then
  set -- *.test.mjs
fi
exec node --test --test-concurrency=1 "$@"
