#!/usr/bin/env bash
# Renders a Rerun recording (.rrd) in the Rerun web viewer, headless, and writes a PNG.
#
#   scripts/screenshot.sh REC.rrd OUT.png [WIDTHxHEIGHT] [SETTLE_SECONDS]
#
# Installs what it needs on a fresh Debian/Ubuntu machine: `chromium` (apt, when missing),
# `playwright-core` (npm, pinned in scripts/screenshot/package.json), the Rerun viewer
# (`pip install rerun-sdk==0.36.3`, when `rerun` is missing). Rendering is software WebGL
# (no GPU): a frame takes a while, so the page is given SETTLE_SECONDS (default 25) after
# the recording has downloaded before the picture is taken. scripts/docs-screenshots.sh
# regenerates the pictures of docs/ with it.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
rrd="${1:?usage: scripts/screenshot.sh REC.rrd OUT.png [WIDTHxHEIGHT] [SETTLE_SECONDS]}"
out="${2:?usage: scripts/screenshot.sh REC.rrd OUT.png [WIDTHxHEIGHT] [SETTLE_SECONDS]}"
size="${3:-1600x900}"
settle="${4:-25}"
[ -f "$rrd" ] || { echo "screenshot: no such file: $rrd" >&2; exit 1; }

if ! command -v chromium >/dev/null 2>&1; then
    echo "screenshot: installing chromium (apt)" >&2
    if [ "$(id -u)" = 0 ]; then apt-get install -y chromium >/dev/null; else sudo apt-get install -y chromium >/dev/null; fi
fi
if [ ! -d "$here/screenshot/node_modules/playwright-core" ]; then
    echo "screenshot: installing playwright-core (npm)" >&2
    (cd "$here/screenshot" && npm install --no-audit --no-fund --silent)
fi
if ! command -v rerun >/dev/null 2>&1; then
    echo "screenshot: installing the Rerun viewer (pip)" >&2
    python3 -m pip install --quiet rerun-sdk==0.36.3
    PATH="$(python3 -c 'import sysconfig; print(sysconfig.get_path("scripts"))'):$PATH"
fi

free_port() { python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])'; }
web_port="$(free_port)"; grpc_port="$(free_port)"; file_port="$(free_port)"
dir="$(cd "$(dirname "$rrd")" && pwd)"; name="$(basename "$rrd")"
pids=()
cleanup() { for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done; }
trap cleanup EXIT
rerun --serve-web --bind 127.0.0.1 --web-viewer-port "$web_port" --port "$grpc_port" >/dev/null 2>&1 &
pids+=($!)
python3 "$here/screenshot/serve.py" "$dir" "$file_port" &
pids+=($!)
for _ in $(seq 100); do
    curl -sf "http://127.0.0.1:$web_port/" >/dev/null 2>&1 && curl -sf "http://127.0.0.1:$file_port/$name" -o /dev/null && break
    sleep 0.2
done
url="http://127.0.0.1:$web_port/?url=$(python3 -c 'import sys,urllib.parse; print(urllib.parse.quote(sys.argv[1], safe=""))' "http://127.0.0.1:$file_port/$name")"
node "$here/screenshot/shot.mjs" "$url" "$out" "${size%x*}" "${size#*x}" "$settle"
