#!/bin/sh
# The operator station's browser tests (docs/operator-station.md): node's test runner with
# playwright-core driving Debian's Chromium against the real `tandem` binary.
#   tests/browser/run.sh                 # all tests
#   tests/browser/run.sh xr.test.mjs     # some
# Env: TANDEM_BIN (default $CARGO_TARGET_DIR/debug/tandem, CARGO_TARGET_DIR default
# /var/tmp/tandem-target), CHROMIUM (default /usr/bin/chromium), TANDEM_KEEP_OUT=1 keeps
# the tests' scratch folders (recordings), TANDEM_SCREENSHOT=PATH writes the screenshot
# elsewhere than docs/operator-station.png.
# Exit 77 (SKIPPED, not a pass) when Chromium is missing or the npm packages cannot be
# installed; otherwise node --test's status.
set -eu
cd "$(dirname "$0")"
CHROMIUM="${CHROMIUM:-/usr/bin/chromium}"
if [ ! -x "$CHROMIUM" ]; then
  echo "SKIPPED: no Chromium at $CHROMIUM (apt-get install chromium, or set CHROMIUM)" >&2
  exit 77
fi
export CHROMIUM
if ! command -v node >/dev/null 2>&1; then
  echo "SKIPPED: no node (Node.js >= 20 runs these tests)" >&2
  exit 77
fi
if [ ! -d node_modules ]; then
  if ! npm ci --no-audit --no-fund; then
    echo "SKIPPED: npm ci failed (registry unreachable?)" >&2
    exit 77
  fi
fi
BIN="${TANDEM_BIN:-${CARGO_TARGET_DIR:-/var/tmp/tandem-target}/debug/tandem}"
if [ ! -x "$BIN" ]; then
  echo "run.sh: no tandem binary at $BIN (cargo build --locked, or set TANDEM_BIN)" >&2
  exit 2
fi
if [ "$#" -eq 0 ]; then
  set -- *.test.mjs
fi
# One test file at a time (each starts a binary and a browser); Node < 20.10 has no flag for it.
if node --help 2>/dev/null | grep -q -- '--test-concurrency'; then
  exec node --test --test-concurrency=1 "$@"
fi
exec node --test "$@"
